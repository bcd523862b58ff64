//! `report.html` and `report.json` from a [`CompareReport`]: a self-contained page a person
//! reads at a glance (inline SVG and CSS, no script, nothing fetched from anywhere) and the
//! same report as JSON. Pure functions: the caller writes the files.
//!
//! The page, top to bottom: title and what was compared, warnings, headline figures, the sweep
//! (when there is one), the records' curves and tables (all of them for a few records, a chosen
//! few for a long sweep), provenance.

mod curves;
mod format;
mod grid;
mod page;
pub mod palette;
mod provenance;
mod record;
mod selection;
mod svg;
mod sweep;
mod tables;
mod ticks;
mod warnings;

use crate::compare::report::CompareReport;
use page::escape;
use std::fmt::Write;

/// The report as a self-contained HTML page.
pub fn report_html(report: &CompareReport) -> String {
    let p = &report.provenance;
    let mut body = format!("<h1>{}</h1>", escape(&report.title));
    let _ = writeln!(
        body,
        "<p class=\"sub\">{} capture · sensor {} · {} render · {} · tprf {}</p>",
        escape(&p.capture_kind),
        escape(&p.sensor),
        escape(&p.method),
        escape(&p.noise_model),
        escape(&report.tool_version)
    );
    body.push_str(&warnings::warnings_section(report));
    if !report.headline.is_empty() {
        body.push_str(&tables::headline_tiles(&report.headline));
    }
    if let Some(sweep) = &report.sweep {
        body.push_str(&sweep::sweep_section(report, sweep));
    }
    body.push_str(&records_section(report));
    body.push_str(&provenance::provenance_section(report));
    page::document(&report.title, &body)
}

/// The records' section: which records are drawn (and why, when not all), then each.
fn records_section(report: &CompareReport) -> String {
    let total = report.records.len();
    let drawn = selection::records_to_draw(report);
    let mut out = format!(
        "<section><h2>{}</h2>",
        if total == 1 { "Record" } else { "Records" }
    );
    if total == 0 {
        out.push_str("<p class=\"note\">The report has no records.</p>");
    }
    if drawn.len() < total {
        let listed: Vec<String> = drawn
            .iter()
            .map(|d| {
                format!(
                    "{} ({})",
                    report.records[d.index].label,
                    d.reasons.join("; ")
                )
            })
            .collect();
        let _ = write!(
            out,
            "<p class=\"note\">Curves are drawn for {} of the {total} records: {}. \
             report.json holds the curves of every record.</p>",
            drawn.len(),
            escape(&listed.join(", "))
        );
    }
    let swept = report
        .sweep
        .as_ref()
        .map(|s| (s.parameter.as_str(), s.parameter_unit.as_str()));
    for d in &drawn {
        out.push_str(&record::record_section(
            &report.records[d.index],
            &d.reasons,
            swept,
        ));
    }
    out.push_str("</section>\n");
    out
}

/// The report as pretty-printed JSON (every field, every curve).
pub fn report_json(report: &CompareReport) -> String {
    // Serialising cannot fail: every map has string keys and every type derives Serialize
    // (non-finite numbers become null, which is how JSON says "no number").
    serde_json::to_string_pretty(report).expect("a CompareReport always serialises")
}
