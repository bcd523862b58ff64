//! Small multiples: one small panel per channel of a multi-zone sensor, laid out as the zones
//! sit on the sensor (each channel's `grid_position`), under one shared legend.

use super::curves::PanelSize;
use super::page::escape;
use super::svg::{self, Swatch};
use crate::compare::report::ChannelReport;
use std::fmt::Write;

/// Where each channel goes: (row, column) 1-based for CSS, and the number of columns. The
/// channels' own grid positions when every channel has one and no two share a cell; else a
/// near-square grid in report order.
pub fn layout(channels: &[&ChannelReport]) -> (Vec<(usize, usize)>, usize) {
    let positions: Option<Vec<[usize; 2]>> = channels.iter().map(|c| c.grid_position).collect();
    if let Some(positions) = positions {
        let distinct = positions
            .iter()
            .enumerate()
            .all(|(i, p)| !positions[..i].contains(p));
        if distinct && !positions.is_empty() {
            let columns = positions.iter().map(|p| p[1]).max().unwrap_or(0) + 1;
            return (
                positions.iter().map(|p| (p[0] + 1, p[1] + 1)).collect(),
                columns,
            );
        }
    }
    let columns = (channels.len() as f64).sqrt().ceil().max(1.0) as usize;
    let cells = (0..channels.len())
        .map(|i| (i / columns + 1, i % columns + 1))
        .collect();
    (cells, columns)
}

/// A legend on its own row above a grid (no frame: it is not a plot).
pub fn legend_row(entries: &[(String, Swatch)]) -> String {
    let mut inner = String::new();
    let end = svg::legend(&mut inner, 4.0, 15.0, entries);
    format!(
        "<svg class=\"legend\" width=\"{w:.0}\" height=\"20\" viewBox=\"0 0 {w:.0} 20\" \
         role=\"img\" aria-label=\"legend\">{inner}</svg>",
        w = end + 4.0
    )
}

/// The grid: each channel's small panel drawn by `panel`, captioned by `caption`.
pub fn small_multiples(
    channels: &[&ChannelReport],
    panel: fn(&mut String, &ChannelReport, PanelSize),
    caption: impl Fn(&ChannelReport) -> String,
) -> String {
    let (cells, columns) = layout(channels);
    let mut out = format!(
        "<div class=\"grid\" style=\"grid-template-columns:repeat({columns},minmax(0,1fr))\">"
    );
    for (channel, (row, column)) in channels.iter().zip(cells) {
        let _ = write!(
            out,
            "<figure style=\"grid-row:{row};grid-column:{column}\"><figcaption>{}</figcaption>",
            escape(&caption(channel))
        );
        panel(&mut out, channel, PanelSize::Small);
        out.push_str("</figure>");
    }
    out.push_str("</div>\n");
    out
}
