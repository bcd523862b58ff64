//! One record's section: its label and scene parameters, its curves (full-size panels for a
//! single channel, small multiples for a multi-zone sensor), and its parameter, metric and
//! layer-share tables.

use super::curves::{PanelSize, curve_panel, stack_legend, stack_panel};
use super::format::{significant, unprefixed};
use super::grid::{legend_row, small_multiples};
use super::page::escape;
use super::palette;
use super::svg::Swatch;
use super::tables::{
    channel_parameters_table, layer_shares_table, metrics_table, parameters_table, signed,
};
use crate::compare::report::{ChannelReport, RecordReport};
use std::fmt::Write;

/// The record's scene parameters as "name = value", the swept one with its unit.
fn parameters_line(record: &RecordReport, swept: Option<(&str, &str)>) -> String {
    record
        .parameters
        .iter()
        .map(|(name, &value)| match swept {
            Some((parameter, unit)) if parameter == name => {
                format!("{name} = {}", unprefixed(value, unit, 4))
            }
            _ => format!("{name} = {}", significant(value, 4)),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A small panel's caption: the channel and its two headline metrics.
fn caption(channel: &ChannelReport) -> String {
    format!(
        "{} · r {} · peak {} bins",
        channel.name,
        significant(channel.metrics.pearson_r, 5),
        signed(channel.metrics.peak_error_bins, 3)
    )
}

/// The record's section. `reasons` say why it was chosen among a sweep's records (empty when
/// every record is drawn); `swept` is the sweep's (parameter, unit).
pub fn record_section(
    record: &RecordReport,
    reasons: &[String],
    swept: Option<(&str, &str)>,
) -> String {
    let mut out = format!(
        "<section class=\"record\"><h3>{}</h3>",
        escape(&record.label)
    );
    let parameters = parameters_line(record, swept);
    if !parameters.is_empty() {
        let _ = write!(
            out,
            "<p class=\"sub\">Scene parameters: {}</p>",
            escape(&parameters)
        );
    }
    if !reasons.is_empty() {
        let _ = write!(
            out,
            "<p class=\"note\">Drawn as: {}.</p>",
            escape(&reasons.join("; "))
        );
    }
    let channels: Vec<&ChannelReport> = record.channels.iter().collect();
    match channels.as_slice() {
        [] => out.push_str("<p class=\"note\">This record has no channels.</p>"),
        [only] => {
            out.push_str("<div class=\"pair\"><figure>");
            curve_panel(&mut out, only, PanelSize::Full);
            out.push_str("</figure><figure>");
            stack_panel(&mut out, only, PanelSize::Full);
            out.push_str("</figure></div>");
            out.push_str("<h3>Fitted parameters</h3>");
            out.push_str(&parameters_table(&only.parameters));
            out.push_str("<h3>Agreement</h3>");
            out.push_str(&metrics_table(&channels));
            out.push_str("<h3>Share of the signal per bounce</h3>");
            out.push_str(&layer_shares_table(&channels));
        }
        several => {
            out.push_str(&legend_row(&[
                ("measured".into(), Swatch::Line(palette::MEASURED)),
                ("simulation, fitted".into(), Swatch::Line(palette::FITTED)),
                (
                    "residual (σ), ±2σ dashed".into(),
                    Swatch::Line(palette::RESIDUAL),
                ),
            ]));
            out.push_str(&small_multiples(several, curve_panel, caption));
            let names: Vec<&str> = several[0].layers.iter().map(|l| l.name.as_str()).collect();
            out.push_str("<h3>Per-bounce stack</h3>");
            out.push_str(&legend_row(&stack_legend(&names)));
            out.push_str(&small_multiples(several, stack_panel, |c| c.name.clone()));
            out.push_str("<h3>Fitted parameters</h3>");
            out.push_str(&channel_parameters_table(several));
            out.push_str("<h3>Agreement</h3>");
            out.push_str(&metrics_table(several));
            out.push_str(
                "<details><summary>Share of the signal per bounce, per time window</summary>",
            );
            out.push_str(&layer_shares_table(several));
            out.push_str("</details>");
        }
    }
    out.push_str("</section>\n");
    out
}
