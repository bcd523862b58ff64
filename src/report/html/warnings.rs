//! The warnings box at the top of the report: the report's own warnings, then every channel's,
//! each distinct text once with where it arose (a sweep can raise the same warning in hundreds
//! of channels; listing each would bury the rest).

use super::page::escape;
use crate::compare::report::CompareReport;
use std::fmt::Write;

/// How many places a repeated warning names before it says "and N more".
const PLACES_NAMED: usize = 4;

/// A distinct channel warning and the "record / channel" places it came from, in report order.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupedWarning {
    pub text: String,
    pub places: Vec<String>,
}

/// Every channel warning, grouped by text, in order of first appearance.
pub fn channel_warnings(report: &CompareReport) -> Vec<GroupedWarning> {
    let mut groups: Vec<GroupedWarning> = Vec::new();
    for record in &report.records {
        for channel in &record.channels {
            for text in &channel.warnings {
                let place = format!("{} / {}", record.label, channel.name);
                match groups.iter_mut().find(|g| &g.text == text) {
                    Some(g) => g.places.push(place),
                    None => groups.push(GroupedWarning {
                        text: text.clone(),
                        places: vec![place],
                    }),
                }
            }
        }
    }
    groups
}

/// The warnings section: prominent when there is anything to say, a quiet line otherwise.
pub fn warnings_section(report: &CompareReport) -> String {
    let grouped = channel_warnings(report);
    if report.warnings.is_empty() && grouped.is_empty() {
        return "<div class=\"ok\">No warnings from the fits or the simulation.</div>\n".into();
    }
    let total = report.warnings.len() + grouped.len();
    let mut out = format!(
        "<section class=\"warnings\"><h2>⚠ {total} warning{}</h2><ul>",
        if total == 1 { "" } else { "s" }
    );
    for w in &report.warnings {
        let _ = write!(out, "<li>{}</li>", escape(w));
    }
    for g in &grouped {
        let named: Vec<&str> = g
            .places
            .iter()
            .take(PLACES_NAMED)
            .map(String::as_str)
            .collect();
        let more = g.places.len().saturating_sub(PLACES_NAMED);
        let rest = if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        };
        let _ = write!(
            out,
            "<li>{} <span class=\"note\">({} channel{}: {}{rest})</span></li>",
            escape(&g.text),
            g.places.len(),
            if g.places.len() == 1 { "" } else { "s" },
            escape(&named.join(", "))
        );
    }
    out.push_str("</ul></section>\n");
    out
}
