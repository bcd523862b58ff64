//! The report's tables: headline figures as tiles, fitted parameters with their standard
//! errors and 95% intervals (one channel's, a grid of zones', or a sweep's global ones), the
//! agreement metrics, and the share of the signal each bounce layer explains per time window.

use super::format::{interval, percent, quantity, significant, with_error};
use super::page::escape;
use crate::compare::report::{ChannelMetrics, ChannelReport, FittedParameter, HeadlineFigure};
use std::fmt::Write;

/// A fixed number of decimals with an explicit sign, for errors whose sign matters
/// ("+0.031", "−0.120").
pub fn signed(value: f64, decimals: usize) -> String {
    if !value.is_finite() {
        return "n/a".into();
    }
    format!("{value:+.decimals$}").replacen('-', "−", 1)
}

/// Headline figures as a row of tiles, value over label.
pub fn headline_tiles(figures: &[HeadlineFigure]) -> String {
    let mut out = String::from("<div class=\"tiles\">");
    for f in figures {
        let _ = write!(
            out,
            "<div class=\"tile\"><div class=\"v\">{}</div><div class=\"l\">{}</div></div>",
            escape(&quantity(f.value, &f.unit, 4)),
            escape(&f.label)
        );
    }
    out.push_str("</div>");
    out
}

/// A table of labelled figures (a sweep's summary), one per row.
pub fn figures_table(figures: &[HeadlineFigure]) -> String {
    let mut out = String::from("<table><tr><th>figure</th><th>value</th></tr>");
    for f in figures {
        let _ = write!(
            out,
            "<tr><td>{}</td><td class=\"n\">{}</td></tr>",
            escape(&f.label),
            escape(&quantity(f.value, &f.unit, 4))
        );
    }
    out.push_str("</table>");
    out
}

/// Fitted parameters, one per row: estimate ± standard error, and the 95% interval.
pub fn parameters_table(parameters: &[FittedParameter]) -> String {
    let mut out = String::from(
        "<table><tr><th>parameter</th><th>estimate ± standard error</th>\
         <th>95% interval</th></tr>",
    );
    for p in parameters {
        let _ = write!(
            out,
            "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
            escape(&p.name),
            escape(&with_error(p.value, p.std_error, &p.unit)),
            escape(&interval(p.ci95, p.std_error, &p.unit))
        );
    }
    out.push_str("</table>");
    out
}

/// Every channel's fitted parameters side by side: a row per channel, a column per parameter
/// name (in order of first appearance), each cell the estimate ± standard error over its 95%
/// interval.
pub fn channel_parameters_table(channels: &[&ChannelReport]) -> String {
    let mut names: Vec<&str> = Vec::new();
    for c in channels {
        for p in &c.parameters {
            if !names.contains(&p.name.as_str()) {
                names.push(&p.name);
            }
        }
    }
    let mut out = String::from("<table><tr><th>channel</th>");
    for name in &names {
        let _ = write!(out, "<th>{}</th>", escape(name));
    }
    out.push_str("</tr>");
    for c in channels {
        let _ = write!(out, "<tr><td>{}</td>", escape(&c.name));
        for name in &names {
            match c.parameters.iter().find(|p| p.name == *name) {
                Some(p) => {
                    let _ = write!(
                        out,
                        "<td class=\"n\">{}<div class=\"ci\">95%: {}</div></td>",
                        escape(&with_error(p.value, p.std_error, &p.unit)),
                        escape(&interval(p.ci95, p.std_error, &p.unit))
                    );
                }
                None => out.push_str("<td>—</td>"),
            }
        }
        out.push_str("</tr>");
    }
    out.push_str("</table>");
    out
}

/// The name of the goodness-of-fit figure for curves in `unit`.
pub fn goodness_name(unit: &str) -> &'static str {
    if unit == "counts" {
        "deviance / dof"
    } else {
        "χ² / dof"
    }
}

/// The metric columns' headers, after the leading label columns.
pub const METRIC_HEADERS: [&str; 9] = [
    "RMSE",
    "NRMSE",
    "Pearson r",
    "goodness",
    "dof",
    "peak error (bins)",
    "peak error (ps)",
    "peak error (mm of path)",
    "EMD (bins)",
];

/// The metric cells of one row, in the order of [`METRIC_HEADERS`].
pub fn metric_cells(m: &ChannelMetrics, unit: &str) -> String {
    let cells = [
        quantity(m.rmse, unit, 3),
        percent(m.nrmse),
        significant(m.pearson_r, 5),
        significant(m.goodness_per_dof, 3),
        m.dof.to_string(),
        signed(m.peak_error_bins, 3),
        signed(m.peak_error_ps, 1),
        signed(m.peak_error_path_mm, 2),
        significant(m.emd_bins, 3),
    ];
    let mut out = String::new();
    for cell in cells {
        let _ = write!(out, "<td class=\"n\">{}</td>", escape(&cell));
    }
    out
}

/// The metric headers, with the goodness column named for `unit`.
pub fn metric_headers(unit: &str) -> String {
    let mut out = String::new();
    for h in METRIC_HEADERS {
        let h = if h == "goodness" {
            goodness_name(unit)
        } else {
            h
        };
        let _ = write!(out, "<th>{}</th>", escape(h));
    }
    out
}

/// The agreement metrics, a row per channel.
pub fn metrics_table(channels: &[&ChannelReport]) -> String {
    let unit = channels.first().map(|c| c.unit.as_str()).unwrap_or("");
    let mut out = format!("<table><tr><th>channel</th>{}</tr>", metric_headers(unit));
    for c in channels {
        let _ = write!(
            out,
            "<tr><td>{}</td>{}</tr>",
            escape(&c.name),
            metric_cells(&c.metrics, &c.unit)
        );
    }
    out.push_str("</table>");
    out
}

/// The share of the measured signal above the floor each layer explains, a row per channel and
/// window, a column per layer name (in order of first appearance).
pub fn layer_shares_table(channels: &[&ChannelReport]) -> String {
    let mut names: Vec<&str> = Vec::new();
    for c in channels {
        for w in &c.layer_shares {
            for (name, _) in &w.shares {
                if !names.contains(&name.as_str()) {
                    names.push(name);
                }
            }
        }
    }
    if names.is_empty() {
        return "<p class=\"note\">No per-window layer shares in this report.</p>".into();
    }
    let mut out = String::from("<table><tr><th>channel</th><th>window</th>");
    for name in &names {
        let _ = write!(out, "<th>{}</th>", escape(name));
    }
    out.push_str("</tr>");
    for c in channels {
        for w in &c.layer_shares {
            let window = format!(
                "{} – {}",
                quantity(w.window_s[0], "s", 4),
                quantity(w.window_s[1], "s", 4)
            );
            let _ = write!(
                out,
                "<tr><td>{}</td><td class=\"n\">{}</td>",
                escape(&c.name),
                escape(&window)
            );
            for name in &names {
                let share = w.shares.iter().find(|(n, _)| n == name).map(|s| s.1);
                let cell = share.map(percent).unwrap_or_else(|| "—".into());
                let _ = write!(out, "<td class=\"n\">{}</td>", escape(&cell));
            }
            out.push_str("</tr>");
        }
    }
    out.push_str("</table>");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_figures_keep_their_sign_and_decimals() {
        assert_eq!(signed(0.0312, 3), "+0.031");
        assert_eq!(signed(-0.12, 3), "−0.120");
        assert_eq!(signed(f64::NAN, 3), "n/a");
    }
}
