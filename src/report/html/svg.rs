//! SVG plot primitives: a plot area with its axes and nice-number ticks, and the marks drawn in
//! it (lines, histogram steps, stems, stacked step areas, reference lines) and beside it
//! (legends). Values are mapped to pixels and clamped to the plot area, so nothing is drawn
//! outside its frame and no clip path (with its document-wide id) is needed.

use super::format::tick_label;
use super::page::escape;
use super::palette::{self, Rgb};
use super::ticks::AxisTicks;
use std::fmt::Write;
use std::ops::Range;

/// A rectangle in SVG pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

/// How an axis is labelled: its title, and the factor tick values are divided by before they
/// are printed (1e-9 for an axis in seconds labelled in ns).
#[derive(Debug, Clone, PartialEq)]
pub struct AxisLabel {
    pub title: String,
    pub scale: f64,
    /// False for an axis whose labels another plot beside it already shows (the curve panel's
    /// time axis, which the residual strip beneath repeats).
    pub tick_labels: bool,
}

/// A plot area: its frame on the page and the data ranges its two axes show.
#[derive(Debug, Clone, PartialEq)]
pub struct Axes {
    pub frame: Rect,
    pub x: AxisTicks,
    pub y: AxisTicks,
}

/// The opening tag of a plot's SVG document, `width` x `height` pixels.
pub fn open(out: &mut String, width: f64, height: f64, description: &str) {
    let _ = write!(
        out,
        "<svg class=\"plot\" width=\"{width:.0}\" \
         height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" role=\"img\" \
         aria-label=\"{}\">",
        escape(description)
    );
}

pub fn close(out: &mut String) {
    out.push_str("</svg>");
}

/// Text at (x, y) with an anchor ("start", "middle", "end") and a CSS class.
pub fn text(out: &mut String, x: f64, y: f64, anchor: &str, class: &str, content: &str) {
    let _ = write!(
        out,
        "<text x=\"{x:.1}\" y=\"{y:.1}\" text-anchor=\"{anchor}\" class=\"{class}\">{}</text>",
        escape(content)
    );
}

impl Axes {
    /// The x pixel of data value `x`, clamped to the frame.
    pub fn px(&self, x: f64) -> f64 {
        self.frame.x + unit_position(x, self.x.lo, self.x.hi) * self.frame.w
    }

    /// The y pixel of data value `y`, clamped to the frame (up is larger).
    pub fn py(&self, y: f64) -> f64 {
        self.frame.y + (1.0 - unit_position(y, self.y.lo, self.y.hi)) * self.frame.h
    }

    /// Gridlines at the ticks (drawn first, beneath the series).
    pub fn grid(&self, out: &mut String) {
        let f = self.frame;
        let mut d = String::new();
        for &t in &self.x.ticks {
            let _ = write!(d, "M{:.1} {:.1}V{:.1}", self.px(t), f.y, f.y + f.h);
        }
        for &t in &self.y.ticks {
            let _ = write!(d, "M{:.1} {:.1}H{:.1}", f.x, self.py(t), f.x + f.w);
        }
        stroke_path(out, &d, palette::GRID, 1.0, None);
    }

    /// The frame (crisp, in its own colour, after the series so it stays whole), tick marks
    /// and labels, and axis titles.
    pub fn frame_and_labels(&self, out: &mut String, x: &AxisLabel, y: &AxisLabel) {
        let f = self.frame;
        let mut d = String::new();
        for &t in &self.x.ticks {
            let _ = write!(d, "M{:.1} {:.1}v4", self.px(t), f.y + f.h + 1.0);
        }
        for &t in &self.y.ticks {
            let _ = write!(d, "M{:.1} {:.1}h-4", f.x - 1.0, self.py(t));
        }
        stroke_path(out, &d, palette::AXIS, 1.0, None);
        let _ = write!(
            out,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" \
             stroke=\"{}\" stroke-width=\"1\" shape-rendering=\"crispEdges\"/>",
            f.x.round() + 0.5,
            f.y.round() + 0.5,
            f.w.round(),
            f.h.round(),
            palette::FRAME.hex()
        );
        if x.tick_labels {
            for &t in &self.x.ticks {
                let label = tick_label(t / x.scale, self.x.step / x.scale);
                text(out, self.px(t), f.y + f.h + 16.0, "middle", "tick", &label);
            }
        }
        let mut widest_label = 0;
        if y.tick_labels {
            for &t in &self.y.ticks {
                let label = tick_label(t / y.scale, self.y.step / y.scale);
                widest_label = widest_label.max(label.chars().count());
                text(out, f.x - 7.0, self.py(t) + 4.0, "end", "tick", &label);
            }
        }
        if !x.title.is_empty() {
            let below = if x.tick_labels { 32.0 } else { 14.0 };
            text(
                out,
                f.x + f.w / 2.0,
                f.y + f.h + below,
                "middle",
                "axis-title",
                &x.title,
            );
        }
        if !y.title.is_empty() {
            // Clear of the widest tick label (about 6.3 px a character at 11 px).
            let clearance = 7.0 + 6.3 * widest_label as f64 + 10.0;
            let (cx, cy) = ((f.x - clearance).max(10.0), f.y + f.h / 2.0);
            let _ = write!(
                out,
                "<text transform=\"translate({cx:.1} {cy:.1}) rotate(-90)\" \
                 text-anchor=\"middle\" class=\"axis-title\">{}</text>",
                escape(&y.title)
            );
        }
    }

    /// A line through `points`, broken wherever a value is not finite.
    pub fn line(
        &self,
        out: &mut String,
        points: impl IntoIterator<Item = (f64, f64)>,
        colour: Rgb,
        width: f64,
    ) {
        let mut d = String::new();
        let mut pen_down = false;
        for (x, y) in points {
            if !(x.is_finite() && y.is_finite()) {
                pen_down = false;
                continue;
            }
            let _ = write!(
                d,
                "{}{:.1} {:.1}",
                if pen_down { "L" } else { "M" },
                self.px(x),
                self.py(y)
            );
            pen_down = true;
        }
        stroke_path(out, &d, colour, width, None);
    }

    /// A histogram: bin i spans [start + i width, start + (i + 1) width) at height values[i];
    /// broken at non-finite values.
    pub fn steps(&self, out: &mut String, bins: Bins, values: &[f64], colour: Rgb, width: f64) {
        stroke_path(out, &self.steps_path(bins, values), colour, width, None);
    }

    fn steps_path(&self, bins: Bins, values: &[f64]) -> String {
        let mut d = String::new();
        for run in finite_runs(values.len(), |i| values[i].is_finite()) {
            for (k, (x0, x1, y)) in self.segments(bins, values, run).into_iter().enumerate() {
                if k == 0 {
                    let _ = write!(d, "M{x0:.1} {y:.1}H{x1:.1}");
                } else {
                    let _ = write!(d, "V{y:.1}H{x1:.1}");
                }
            }
        }
        d
    }

    /// The horizontal pieces (x from, x to, y) of a step curve over the bins in `run`, in
    /// pixels at the 0.1 px the path is written with, neighbours at one height merged (a flat
    /// floor is one piece, not 128), which keeps a long sweep's page small.
    fn segments(&self, bins: Bins, values: &[f64], run: Range<usize>) -> Vec<(f64, f64, f64)> {
        let tenth = |v: f64| (v * 10.0).round() / 10.0;
        let mut pieces: Vec<(f64, f64, f64)> = Vec::new();
        for i in run {
            let y = tenth(self.py(values[i]));
            let x1 = tenth(self.px(bins.edge(i + 1)));
            match pieces.last_mut() {
                Some(last) if last.2 == y => last.1 = x1,
                _ => pieces.push((tenth(self.px(bins.edge(i))), x1, y)),
            }
        }
        pieces
    }

    /// A vertical stem from `base` to each value at the bin centres (the residual strip).
    pub fn stems(&self, out: &mut String, bins: Bins, values: &[f64], base: f64, colour: Rgb) {
        let y0 = self.py(base);
        let mut d = String::new();
        for (i, &v) in values.iter().enumerate() {
            if v.is_finite() {
                let _ = write!(
                    d,
                    "M{:.1} {y0:.1}V{:.1}",
                    self.px(bins.centre(i)),
                    self.py(v)
                );
            }
        }
        // Wide enough to read at 128 bins in a small panel, narrow enough not to merge.
        let width = (self.frame.w / values.len().max(1) as f64 * 0.6).clamp(1.0, 3.0);
        stroke_path(out, &d, colour, width, None);
    }

    /// The area between two step curves (`lower` beneath `upper`, bin by bin), filled.
    /// Non-finite bins are left out of the area.
    pub fn step_band(&self, out: &mut String, bins: Bins, lower: &[f64], upper: &[f64], fill: Rgb) {
        let mut d = String::new();
        let n = lower.len().min(upper.len());
        // One polygon per run of finite bins: along the top left to right, back along the
        // bottom right to left.
        for run in finite_runs(n, |i| lower[i].is_finite() && upper[i].is_finite()) {
            for (k, (x0, x1, y)) in self
                .segments(bins, upper, run.clone())
                .into_iter()
                .enumerate()
            {
                if k == 0 {
                    let _ = write!(d, "M{x0:.1} {y:.1}H{x1:.1}");
                } else {
                    let _ = write!(d, "V{y:.1}H{x1:.1}");
                }
            }
            for (x0, _, y) in self.segments(bins, lower, run).into_iter().rev() {
                let _ = write!(d, "V{y:.1}H{x0:.1}");
            }
            d.push('Z');
        }
        if !d.is_empty() {
            let _ = write!(
                out,
                "<path d=\"{d}\" fill=\"{}\" stroke=\"none\"/>",
                fill.hex()
            );
        }
    }

    /// A horizontal line across the plot at `y` (a zero line, a ±2σ guide), dashed if asked.
    pub fn hline(&self, out: &mut String, y: f64, colour: Rgb, dashed: bool) {
        if !(y.is_finite() && y >= self.y.lo && y <= self.y.hi) {
            return;
        }
        let d = format!(
            "M{:.1} {:.1}H{:.1}",
            self.frame.x,
            self.py(y),
            self.frame.x + self.frame.w
        );
        stroke_path(out, &d, colour, 1.0, dashed.then_some("4 3"));
    }

    /// Points as small squares (sweep plots, where a reader wants to see each record).
    pub fn markers(&self, out: &mut String, points: &[(f64, f64)], colour: Rgb, size: f64) {
        let mut d = String::new();
        for &(x, y) in points {
            if x.is_finite() && y.is_finite() {
                let _ = write!(
                    d,
                    "M{:.1} {:.1}h{size:.1}v{size:.1}h-{size:.1}Z",
                    self.px(x) - size / 2.0,
                    self.py(y) - size / 2.0
                );
            }
        }
        if !d.is_empty() {
            let _ = write!(out, "<path d=\"{d}\" fill=\"{}\"/>", colour.hex());
        }
    }

    /// A note in the middle of an empty plot area.
    pub fn empty_note(&self, out: &mut String, note: &str) {
        let f = self.frame;
        text(
            out,
            f.x + f.w / 2.0,
            f.y + f.h / 2.0,
            "middle",
            "empty",
            note,
        );
    }
}

/// A histogram's bins on the data axis: bin i spans [start + i width, start + (i + 1) width).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bins {
    pub start: f64,
    pub width: f64,
}

impl Bins {
    pub fn edge(self, i: usize) -> f64 {
        self.start + i as f64 * self.width
    }
    pub fn centre(self, i: usize) -> f64 {
        self.start + (i as f64 + 0.5) * self.width
    }
}

/// Where `v` sits in [lo, hi] as a fraction clamped to [0, 1]; 0 for a value or range that is
/// not a number (the callers skip those; this keeps "NaN" out of the SVG whatever happens).
fn unit_position(v: f64, lo: f64, hi: f64) -> f64 {
    let t = (v - lo) / (hi - lo);
    if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) }
}

/// The maximal runs of consecutive indices below `n` where `finite(i)` holds.
fn finite_runs(n: usize, finite: impl Fn(usize) -> bool) -> Vec<Range<usize>> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < n {
        if !finite(i) {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && finite(i) {
            i += 1;
        }
        runs.push(start..i);
    }
    runs
}

fn stroke_path(out: &mut String, d: &str, colour: Rgb, width: f64, dash: Option<&str>) {
    if d.is_empty() {
        return;
    }
    let dash = dash
        .map(|p| format!(" stroke-dasharray=\"{p}\""))
        .unwrap_or_default();
    let _ = write!(
        out,
        "<path d=\"{d}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{width:.1}\" \
         stroke-linejoin=\"round\"{dash}/>",
        colour.hex()
    );
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Swatch {
    Line(Rgb),
    Fill(Rgb),
}

/// A legend in one row starting at (x, y), entries left to right; returns the x where it ends.
pub fn legend(out: &mut String, x: f64, y: f64, entries: &[(String, Swatch)]) -> f64 {
    let mut at = x;
    for (label, swatch) in entries {
        match swatch {
            Swatch::Line(c) => {
                stroke_path(out, &format!("M{at:.1} {:.1}h18", y - 4.0), *c, 2.0, None)
            }
            Swatch::Fill(c) => {
                let _ = write!(
                    out,
                    "<rect x=\"{at:.1}\" y=\"{:.1}\" width=\"14\" height=\"10\" fill=\"{}\"/>",
                    y - 9.0,
                    c.hex()
                );
            }
        }
        text(out, at + 22.0, y, "start", "legend", label);
        // A rough width per character of an 11.5 px sans font: legends are short.
        at += 22.0 + 6.3 * label.chars().count() as f64 + 16.0;
    }
    at
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::html::ticks::inside;

    fn axes() -> Axes {
        Axes {
            frame: Rect {
                x: 10.0,
                y: 20.0,
                w: 100.0,
                h: 50.0,
            },
            x: inside(0.0, 10.0, 5),
            y: inside(0.0, 1.0, 5),
        }
    }

    #[test]
    fn values_map_into_the_frame_and_are_clamped_to_it() {
        let a = axes();
        assert_eq!((a.px(0.0), a.px(10.0), a.px(5.0)), (10.0, 110.0, 60.0));
        assert_eq!((a.py(0.0), a.py(1.0)), (70.0, 20.0));
        assert_eq!((a.px(-3.0), a.py(7.0)), (10.0, 20.0));
    }

    #[test]
    fn a_line_breaks_at_a_missing_value() {
        let mut out = String::new();
        axes().line(
            &mut out,
            [(0.0, 0.0), (5.0, f64::NAN), (6.0, 1.0), (10.0, 0.0)],
            palette::FITTED,
            2.0,
        );
        assert!(
            out.contains("d=\"M10.0 70.0M70.0 20.0L110.0 70.0\""),
            "{out}"
        );
    }

    #[test]
    fn steps_go_across_each_bin_then_up_or_down_to_the_next() {
        let mut out = String::new();
        let bins = Bins {
            start: 0.0,
            width: 5.0,
        };
        axes().steps(&mut out, bins, &[0.0, 1.0], palette::MEASURED, 1.0);
        assert!(out.contains("d=\"M10.0 70.0H60.0V20.0H110.0\""), "{out}");
        // Bins at one height are one piece; a missing value ends the curve.
        let mut out = String::new();
        let quarters = Bins {
            start: 0.0,
            width: 2.5,
        };
        let values = [0.0, 0.0, 1.0, f64::NAN];
        axes().steps(&mut out, quarters, &values, palette::MEASURED, 1.0);
        assert!(out.contains("d=\"M10.0 70.0H60.0V20.0H85.0\""), "{out}");
    }

    #[test]
    fn a_band_is_closed_along_its_lower_edge() {
        let mut out = String::new();
        let bins = Bins {
            start: 0.0,
            width: 5.0,
        };
        axes().step_band(&mut out, bins, &[0.0, 0.0], &[1.0, 0.5], palette::layer(0));
        assert!(
            out.contains("d=\"M10.0 20.0H60.0V45.0H110.0V70.0H10.0Z\""),
            "{out}"
        );
    }
}
