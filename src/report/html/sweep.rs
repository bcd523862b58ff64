//! A sweep's section: each metric (and the per-record gain and floor) against the swept
//! parameter, a line per channel with one channel highlighted (the centre zone of a grid); the
//! global parameters and summary fitted in-sample, the held-out figures and the records
//! reported apart each in their own table; and every row in a collapsible table.

use super::format::{significant, unprefixed};
use super::grid::legend_row;
use super::page::escape;
use super::palette;
use super::svg::{self, Axes, AxisLabel, Rect, Swatch};
use super::tables::{figures_table, metric_cells, metric_headers, parameters_table};
use super::ticks::{extent, inside, rounded_out};
use crate::compare::report::{CompareReport, SweepReport, SweepRow};
use std::fmt::Write;

/// One plotted figure of a sweep row.
struct SweepFigure {
    title: &'static str,
    value: fn(&SweepRow) -> f64,
    /// Draw a line at zero (signed figures).
    zero_line: bool,
    /// Tick values are divided by this before they are printed (0.01 for a percentage).
    label_scale: f64,
    /// The figure is in the channels' unit (counts, V), which its title then names.
    in_channel_unit: bool,
}

const FIGURES: [SweepFigure; 7] = [
    SweepFigure {
        title: "peak error (bins)",
        value: |r| r.metrics.peak_error_bins,
        zero_line: true,
        label_scale: 1.0,
        in_channel_unit: false,
    },
    SweepFigure {
        title: "Pearson r",
        value: |r| r.metrics.pearson_r,
        zero_line: false,
        label_scale: 1.0,
        in_channel_unit: false,
    },
    SweepFigure {
        title: "goodness per dof",
        value: |r| r.metrics.goodness_per_dof,
        zero_line: false,
        label_scale: 1.0,
        in_channel_unit: false,
    },
    SweepFigure {
        title: "NRMSE (%)",
        value: |r| r.metrics.nrmse,
        zero_line: false,
        label_scale: 0.01,
        in_channel_unit: false,
    },
    SweepFigure {
        title: "EMD (bins)",
        value: |r| r.metrics.emd_bins,
        zero_line: false,
        label_scale: 1.0,
        in_channel_unit: false,
    },
    SweepFigure {
        title: "gain",
        value: |r| r.gain,
        zero_line: false,
        label_scale: 1.0,
        in_channel_unit: false,
    },
    SweepFigure {
        title: "floor",
        value: |r| r.floor,
        zero_line: false,
        label_scale: 1.0,
        in_channel_unit: true,
    },
];

/// The channel to highlight: the centre cell of the first record's grid when the grid has one
/// (odd rows and columns), else the first channel in the rows.
pub fn highlighted_channel(report: &CompareReport, sweep: &SweepReport) -> Option<String> {
    if let Some(record) = report.records.first() {
        let positions: Vec<[usize; 2]> = record
            .channels
            .iter()
            .filter_map(|c| c.grid_position)
            .collect();
        if !positions.is_empty() {
            let rows = positions.iter().map(|p| p[0]).max().unwrap_or(0) + 1;
            let columns = positions.iter().map(|p| p[1]).max().unwrap_or(0) + 1;
            if rows % 2 == 1 && columns % 2 == 1 {
                let centre = [rows / 2, columns / 2];
                if let Some(c) = record
                    .channels
                    .iter()
                    .find(|c| c.grid_position == Some(centre))
                {
                    return Some(c.name.clone());
                }
            }
        }
    }
    sweep.rows.first().map(|r| r.channel.clone())
}

/// The unit of the channels' curves (the first channel's; a sweep is of one kind).
fn channel_unit(report: &CompareReport) -> String {
    report
        .records
        .first()
        .and_then(|r| r.channels.first())
        .map(|c| c.unit.clone())
        .unwrap_or_default()
}

impl SweepFigure {
    fn title_in(&self, unit: &str) -> String {
        if self.in_channel_unit && !unit.is_empty() {
            format!("{} ({unit})", self.title)
        } else {
            self.title.to_string()
        }
    }
}

/// The channel names in order of first appearance in the rows.
fn channel_names(sweep: &SweepReport) -> Vec<&str> {
    let mut names: Vec<&str> = Vec::new();
    for r in &sweep.rows {
        if !names.contains(&r.channel.as_str()) {
            names.push(&r.channel);
        }
    }
    names
}

/// One channel's (swept value, figure) points, in order of the swept value.
fn channel_points(
    sweep: &SweepReport,
    channel: &str,
    value: fn(&SweepRow) -> f64,
) -> Vec<(f64, f64)> {
    let mut points: Vec<(f64, f64)> = sweep
        .rows
        .iter()
        .filter(|r| r.channel == channel)
        .map(|r| (r.value, value(r)))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points
}

fn sweep_plot(
    out: &mut String,
    sweep: &SweepReport,
    figure: &SweepFigure,
    unit: &str,
    highlight: Option<&str>,
) {
    let title = figure.title_in(unit);
    let (width, height) = (580.0, 250.0);
    let frame = Rect {
        x: 66.0,
        y: 12.0,
        w: width - 66.0 - 14.0,
        h: height - 12.0 - 46.0,
    };
    svg::open(
        out,
        width,
        height,
        &format!("{title} against {}", sweep.parameter),
    );
    let (xlo, xhi) = extent(sweep.rows.iter().map(|r| r.value)).unwrap_or((0.0, 1.0));
    let ys = sweep.rows.iter().map(figure.value);
    let (ylo, yhi) = extent(ys.chain(figure.zero_line.then_some(0.0))).unwrap_or((0.0, 1.0));
    let axes = Axes {
        frame,
        x: inside(xlo, xhi, 6),
        y: rounded_out(ylo, yhi, 5),
    };
    axes.grid(out);
    if figure.zero_line {
        axes.hline(out, 0.0, palette::AXIS, false);
    }
    let names = channel_names(sweep);
    for name in names.iter().filter(|n| Some(**n) != highlight) {
        axes.line(
            out,
            channel_points(sweep, name, figure.value),
            palette::OTHER_CHANNEL,
            1.0,
        );
    }
    if let Some(name) = highlight {
        let points = channel_points(sweep, name, figure.value);
        axes.line(out, points.iter().copied(), palette::FITTED, 2.0);
        axes.markers(out, &points, palette::FITTED, 4.0);
    }
    let unit = if sweep.parameter_unit.is_empty() {
        String::new()
    } else {
        format!(" ({})", sweep.parameter_unit)
    };
    axes.frame_and_labels(
        out,
        &AxisLabel {
            title: format!("{}{unit}", sweep.parameter),
            scale: 1.0,
            tick_labels: true,
        },
        &AxisLabel {
            title,
            scale: figure.label_scale,
            tick_labels: true,
        },
    );
    svg::close(out);
}

/// Up to this many rows the table lists every one; past it (a sweep of hundreds of records),
/// the highlighted channel's, so the page stays small (report.json has every row).
const ROWS_LISTED_UP_TO: usize = 1500;

/// The rows as a table (collapsed: a reader opens it when the plots raise a question).
fn rows_table(sweep: &SweepReport, unit: &str, highlight: Option<&str>) -> String {
    let total = sweep.rows.len();
    let listed: Vec<&SweepRow> = if total <= ROWS_LISTED_UP_TO {
        sweep.rows.iter().collect()
    } else {
        sweep
            .rows
            .iter()
            .filter(|r| Some(r.channel.as_str()) == highlight)
            .take(ROWS_LISTED_UP_TO)
            .collect()
    };
    let summary = if listed.len() == total {
        format!("All {total} rows (record × channel)")
    } else {
        format!(
            "{} of the {total} rows ({}; report.json holds every row)",
            listed.len(),
            highlight.unwrap_or("the first channel")
        )
    };
    let mut out = format!(
        "<details><summary>{}</summary><table><tr><th>record</th>\
         <th>{}</th><th>channel</th>{}<th>gain</th><th>floor</th></tr>",
        escape(&summary),
        escape(&sweep.parameter),
        metric_headers(unit)
    );
    for r in listed {
        let _ = write!(
            out,
            "<tr><td>{}</td><td class=\"n\">{}</td><td>{}</td>{}<td class=\"n\">{}</td>\
             <td class=\"n\">{}</td></tr>",
            escape(&r.record),
            escape(&unprefixed(r.value, &sweep.parameter_unit, 4)),
            escape(&r.channel),
            metric_cells(&r.metrics, unit),
            escape(&significant(r.gain, 4)),
            escape(&significant(r.floor, 4))
        );
    }
    out.push_str("</table></details>");
    out
}

/// The sweep's section.
pub fn sweep_section(report: &CompareReport, sweep: &SweepReport) -> String {
    let records = report.records.len();
    let mut out = format!(
        "<section><h2>Sweep over {} ({records} record{})</h2>",
        escape(&sweep.parameter),
        if records == 1 { "" } else { "s" }
    );
    out.push_str("<h3>In-sample summary</h3>");
    out.push_str(&figures_table(&sweep.summary));
    out.push_str("<h3>Global parameters (fitted once across the sweep)</h3>");
    if sweep.global.is_empty() {
        out.push_str("<p class=\"note\">None were fitted across the sweep.</p>");
    } else {
        out.push_str(&parameters_table(&sweep.global));
    }
    if let Some(held) = &sweep.held_out {
        let _ = write!(
            out,
            "<h3>Held out</h3><p class=\"sub\">{}</p>",
            escape(&held.split)
        );
        out.push_str("<p class=\"note\">Global parameters fitted on the fitting part:</p>");
        out.push_str(&parameters_table(&held.global));
        out.push_str("<p class=\"note\">Scored on the records the fit did not see:</p>");
        out.push_str(&figures_table(&held.summary));
    }
    if !sweep.apart.is_empty() {
        out.push_str("<h3>Reported apart (outside the scored range)</h3>");
        out.push_str(&figures_table(&sweep.apart));
    }
    let unit = channel_unit(report);
    let highlight = highlighted_channel(report, sweep);
    let mut legend = Vec::new();
    if let Some(name) = &highlight {
        legend.push((name.clone(), Swatch::Line(palette::FITTED)));
    }
    if channel_names(sweep).len() > 1 {
        legend.push((
            "other channels".into(),
            Swatch::Line(palette::OTHER_CHANNEL),
        ));
    }
    out.push_str("<h3>Figures against the swept parameter</h3>");
    out.push_str(&legend_row(&legend));
    out.push_str("<div class=\"grid\" style=\"grid-template-columns:repeat(2,minmax(0,1fr))\">");
    for figure in &FIGURES {
        let _ = write!(
            out,
            "<figure><figcaption>{}</figcaption>",
            escape(&figure.title_in(&unit))
        );
        sweep_plot(&mut out, sweep, figure, &unit, highlight.as_deref());
        out.push_str("</figure>");
    }
    out.push_str("</div>");
    out.push_str(&rows_table(sweep, &unit, highlight.as_deref()));
    out.push_str(
        "<p class=\"note\">Peak error is the fitted simulation's peak minus the measured \
         one.</p>",
    );
    out.push_str("</section>\n");
    out
}
