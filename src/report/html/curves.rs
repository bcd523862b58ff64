//! The curve panel of one channel: measured against the fitted simulation with the residuals
//! in a strip beneath on the same time axis, and the per-bounce stack (the fitted floor and
//! each bounce layer piled up to the fitted curve, the measurement over it). Full size for a
//! single channel, small for a cell of the small-multiples grid.

use super::format::prefix_for;
use super::palette::{self, Rgb};
use super::svg::{self, Axes, AxisLabel, Bins, Rect, Swatch};
use super::ticks::{AxisTicks, extent, inside, rounded_out};
use crate::compare::report::ChannelReport;

/// Full size (one channel on its own) or small (a cell of a grid of zones).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PanelSize {
    Full,
    Small,
}

/// Pixel layout of a panel: margins, plot heights, and how many ticks an axis aims for.
struct Dims {
    width: f64,
    left: f64,
    right: f64,
    top: f64,
    plot_h: f64,
    gap: f64,
    residual_h: f64,
    bottom: f64,
    ticks: usize,
    legend: bool,
}

impl PanelSize {
    fn dims(self) -> Dims {
        match self {
            PanelSize::Full => Dims {
                width: 760.0,
                left: 66.0,
                right: 16.0,
                top: 26.0,
                plot_h: 240.0,
                gap: 12.0,
                residual_h: 84.0,
                bottom: 44.0,
                ticks: 6,
                legend: true,
            },
            PanelSize::Small => Dims {
                width: 380.0,
                left: 58.0,
                right: 10.0,
                top: 8.0,
                plot_h: 130.0,
                gap: 10.0,
                residual_h: 50.0,
                bottom: 40.0,
                ticks: 4,
                legend: false,
            },
        }
    }
}

/// Residuals beyond this many standard deviations are drawn at the strip's edge (the strip
/// keeps a readable scale when one bin is far off).
const RESIDUAL_CLIP_SIGMA: f64 = 12.0;

/// Whether the channel's axis can place its bins (a finite start and a positive finite width);
/// a malformed report's curves are not drawn rather than drawn at made-up times.
fn axis_usable(channel: &ChannelReport) -> bool {
    let a = channel.axis;
    a.start_s.is_finite() && a.width_s.is_finite() && a.width_s > 0.0
}

/// The note an empty plot area shows, if any: no bins, or an axis that cannot place them.
fn empty_reason(channel: &ChannelReport) -> Option<&'static str> {
    if !axis_usable(channel) {
        Some("the time axis has no usable bin width")
    } else if channel.measured.is_empty() {
        Some("no bins in this channel")
    } else {
        None
    }
}

/// The channel's bins, and the time axis over them labelled in a prefixed unit of seconds.
fn time_axis(channel: &ChannelReport, ticks: usize) -> (Bins, AxisTicks, AxisLabel) {
    let bins = Bins {
        start: channel.axis.start_s,
        width: channel.axis.width_s,
    };
    let end = bins.edge(channel.measured.len());
    let (prefix, scale) = prefix_for(bins.start.abs().max(end.abs()), "s");
    let calibration = if channel.axis.calibrated {
        ""
    } else {
        ", bin width assumed"
    };
    let label = AxisLabel {
        title: format!("time ({prefix}s{calibration})"),
        scale,
        tick_labels: true,
    };
    (bins, inside(bins.start, end, ticks), label)
}

/// The value axis over `values`: starting at zero when the data sit well above it (counts),
/// labelled in the channel's unit with a prefix where it takes one (mV).
fn value_axis(
    unit: &str,
    values: impl IntoIterator<Item = f64>,
    ticks: usize,
) -> (AxisTicks, AxisLabel) {
    let (mut lo, hi) = extent(values).unwrap_or((0.0, 1.0));
    if lo > 0.0 && lo < 0.3 * hi {
        lo = 0.0;
    }
    let axis = rounded_out(lo, hi, ticks);
    let (prefix, scale) = prefix_for(axis.lo.abs().max(axis.hi.abs()), unit);
    let label = AxisLabel {
        title: format!("{prefix}{unit}"),
        scale,
        tick_labels: true,
    };
    (axis, label)
}

/// Measured against fitted, with the residual strip beneath, as one SVG.
pub fn curve_panel(out: &mut String, channel: &ChannelReport, size: PanelSize) {
    let d = size.dims();
    let height = d.top + d.plot_h + d.gap + d.residual_h + d.bottom;
    svg::open(
        out,
        d.width,
        height,
        &format!(
            "{}: measured against the fitted simulation, residuals beneath",
            channel.name
        ),
    );
    let (bins, time, time_label) = time_axis(channel, d.ticks);
    let (values, value_label) = value_axis(
        &channel.unit,
        channel.measured.iter().chain(&channel.fitted).copied(),
        d.ticks,
    );
    let plot_w = d.width - d.left - d.right;
    let curves = Axes {
        frame: Rect {
            x: d.left,
            y: d.top,
            w: plot_w,
            h: d.plot_h,
        },
        x: time.clone(),
        y: values,
    };
    curves.grid(out);
    let reason = empty_reason(channel);
    if let Some(reason) = reason {
        curves.empty_note(out, reason);
    } else {
        curves.steps(out, bins, &channel.measured, palette::MEASURED, 1.3);
        let centres = (0..channel.fitted.len()).map(|i| (bins.centre(i), channel.fitted[i]));
        curves.line(out, centres, palette::FITTED, 2.0);
    }
    let hidden_time = AxisLabel {
        title: String::new(),
        tick_labels: false,
        ..time_label.clone()
    };
    curves.frame_and_labels(out, &hidden_time, &value_label);
    if d.legend {
        svg::legend(
            out,
            d.left,
            d.top - 9.0,
            &[
                ("measured".into(), Swatch::Line(palette::MEASURED)),
                ("simulation, fitted".into(), Swatch::Line(palette::FITTED)),
                ("residual".into(), Swatch::Line(palette::RESIDUAL)),
            ],
        );
    }

    let largest = extent(channel.residual.iter().map(|r| r.abs()))
        .map(|(_, hi)| hi)
        .unwrap_or(0.0);
    let reach = largest.clamp(3.0, RESIDUAL_CLIP_SIGMA);
    let residuals = Axes {
        frame: Rect {
            x: d.left,
            y: d.top + d.plot_h + d.gap,
            w: plot_w,
            h: d.residual_h,
        },
        x: time,
        y: rounded_out(-reach, reach, 2),
    };
    residuals.grid(out);
    for guide in [-2.0, 2.0] {
        residuals.hline(out, guide, palette::AXIS, true);
    }
    residuals.hline(out, 0.0, palette::AXIS, false);
    if reason.is_none() {
        residuals.stems(out, bins, &channel.residual, 0.0, palette::RESIDUAL);
    }
    residuals.frame_and_labels(
        out,
        &time_label,
        &AxisLabel {
            title: "resid. (σ)".into(),
            scale: 1.0,
            tick_labels: true,
        },
    );
    svg::close(out);
}

/// The cumulative bottoms and tops of the stack: the floor from zero, then each layer on the
/// ones before it, bin by bin.
fn stack_bounds(channel: &ChannelReport) -> Vec<(Vec<f64>, Vec<f64>)> {
    let n = channel.measured.len();
    let mut base = vec![channel.floor; n];
    let mut bounds = vec![(vec![0.0; n], base.clone())];
    for layer in &channel.layers {
        let top: Vec<f64> = (0..n)
            .map(|i| base[i] + layer.values.get(i).copied().unwrap_or(f64::NAN))
            .collect();
        bounds.push((base, top.clone()));
        base = top;
    }
    bounds
}

/// The colour of the stack's band `index` (0 is the floor).
fn band_colour(index: usize) -> Rgb {
    if index == 0 {
        palette::FLOOR
    } else {
        palette::layer(index - 1)
    }
}

/// The legend entries of the per-bounce stack for these layer names.
pub fn stack_legend(layer_names: &[&str]) -> Vec<(String, Swatch)> {
    let mut entries = vec![("floor".to_string(), Swatch::Fill(band_colour(0)))];
    for (i, name) in layer_names.iter().enumerate() {
        entries.push((name.to_string(), Swatch::Fill(band_colour(i + 1))));
    }
    entries.push(("measured".into(), Swatch::Line(palette::MEASURED)));
    entries
}

/// The per-bounce stack as one SVG: the floor and each layer filled, piled up to the fitted
/// curve, the measurement drawn over them.
pub fn stack_panel(out: &mut String, channel: &ChannelReport, size: PanelSize) {
    let d = size.dims();
    let height = d.top + d.plot_h + d.bottom;
    svg::open(
        out,
        d.width,
        height,
        &format!(
            "{}: the fitted simulation split by bounce, the measurement over it",
            channel.name
        ),
    );
    let (bins, time, time_label) = time_axis(channel, d.ticks);
    let bounds = stack_bounds(channel);
    let tops = bounds.iter().flat_map(|(_, top)| top.iter().copied());
    let (values, value_label) = value_axis(
        &channel.unit,
        channel.measured.iter().copied().chain(tops).chain([0.0]),
        d.ticks,
    );
    let axes = Axes {
        frame: Rect {
            x: d.left,
            y: d.top,
            w: d.width - d.left - d.right,
            h: d.plot_h,
        },
        x: time,
        y: values,
    };
    axes.grid(out);
    match empty_reason(channel) {
        Some(reason) => axes.empty_note(out, reason),
        None => {
            for (i, (lower, upper)) in bounds.iter().enumerate() {
                axes.step_band(out, bins, lower, upper, band_colour(i));
            }
            if channel.layers.is_empty() {
                axes.empty_note(out, "no per-bounce split in this report");
            }
            axes.steps(out, bins, &channel.measured, palette::MEASURED, 1.3);
        }
    }
    axes.frame_and_labels(out, &time_label, &value_label);
    if d.legend {
        let names: Vec<&str> = channel.layers.iter().map(|l| l.name.as_str()).collect();
        svg::legend(out, d.left, d.top - 9.0, &stack_legend(&names));
    }
    svg::close(out);
}
