//! The error-against-time plot: relative L1 error over wall seconds on log-log axes, one line
//! with markers per method, as SVG text.

use plotters::prelude::*;

/// One method's points, (wall seconds, relative L1 error), in order of effort.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

#[derive(Debug, thiserror::Error)]
#[error("cannot draw the plot: {0}")]
pub struct PlotError(String);

/// Stroke width of the series lines; the axes and ticks are drawn 1 wide, so the series are the
/// SVG's only polylines of this width.
pub const SERIES_STROKE_WIDTH: u32 = 2;

/// Line colours, one per series in order (colour-blind-safe Okabe-Ito).
const COLOURS: [RGBColor; 4] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
];

/// An SVG document of `width` x `height` pixels plotting every series under a `title` line and a
/// smaller `subtitle` line, with a dashed line at `reference_noise` (the error the reference
/// itself is expected to have) when given. Points that a log axis cannot show (zero, negative or
/// not finite) are left out.
pub fn error_time_svg(
    title: &str,
    subtitle: &str,
    series: &[Series],
    reference_noise: Option<f64>,
    (width, height): (u32, u32),
) -> Result<String, PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError(e.to_string());
    let shown: Vec<Series> = series
        .iter()
        .map(|s| Series {
            name: s.name.clone(),
            points: s
                .points
                .iter()
                .copied()
                .filter(|&(x, y)| x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite())
                .collect(),
        })
        .collect();
    let xs = decade_range(shown.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let noise = reference_noise.filter(|v| *v > 0.0 && v.is_finite());
    let ys = decade_range(
        shown
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .chain(noise),
    );

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let area = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&area)
            .caption(subtitle, ("sans-serif", 16))
            .margin(20)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((xs.0..xs.1).log_scale(), (ys.0..ys.1).log_scale())
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("wall time of the render (s)")
            .y_desc("relative L1 error of the total")
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .x_label_formatter(&|x| tick_label(*x))
            .y_label_formatter(&|y| tick_label(*y))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| err(&e))?;
        for (i, s) in shown.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    s.points.clone(),
                    colour.stroke_width(SERIES_STROKE_WIDTH),
                ))
                .map_err(|e| err(&e))?
                .label(s.name.clone())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 18, y + 5)], colour.filled())
                });
            chart
                .draw_series(s.points.iter().map(|&p| Circle::new(p, 4, colour.filled())))
                .map_err(|e| err(&e))?;
        }
        if let Some(level) = noise {
            let grey = RGBColor(90, 90, 90);
            chart
                .draw_series(DashedLineSeries::new(
                    [(xs.0, level), (xs.1, level)],
                    8,
                    5,
                    grey.stroke_width(1),
                ))
                .map_err(|e| err(&e))?
                .label("reference's own expected error")
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], grey.stroke_width(1))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}

/// Whole decades holding every value (one decade around 1 when there are none), widened by a
/// hair so rounding in the axis's tick placement keeps the end decades.
fn decade_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo > hi {
        return (0.1, 10.0);
    }
    let (mut a, mut b) = (lo.log10().floor(), hi.log10().ceil());
    if a == b {
        a -= 0.5;
        b += 0.5;
    }
    (10f64.powf(a) * 0.999, 10f64.powf(b) * 1.001)
}

/// `1e-3`, `2e-3`, `10`: short labels that stay readable on a log axis.
fn tick_label(v: f64) -> String {
    let exponent = v.abs().log10().floor() as i32;
    if (-2..=3).contains(&exponent) {
        format!("{}", (v * 1e6).round() / 1e6)
    } else {
        let mantissa = v / 10f64.powi(exponent);
        format!("{}e{exponent}", (mantissa * 100.0).round() / 100.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_cover_the_data_in_decades() {
        let (a, b) = decade_range([0.002, 0.3].into_iter());
        assert!((a / 1e-3 - 0.999).abs() < 1e-12 && (b - 1.001).abs() < 1e-12);
        let (a, b) = decade_range([1.0].into_iter());
        assert!(a < 1.0 && b > 1.0);
        assert_eq!(decade_range(std::iter::empty()), (0.1, 10.0));
        assert_eq!(tick_label(0.01), "0.01");
        assert_eq!(tick_label(2e-5), "2e-5");
    }

    #[test]
    fn one_polyline_per_series() {
        let series = vec![
            Series {
                name: "path".into(),
                points: vec![(0.01, 0.1), (0.1, 0.03), (1.0, 0.01)],
            },
            Series {
                name: "cells".into(),
                points: vec![(0.5, 0.02), (4.0, 0.004)],
            },
        ];
        let svg = error_time_svg("test", "reference", &series, Some(2e-3), (800, 500)).unwrap();
        assert!(svg.contains("<svg"));
        let series_lines = format!("stroke-width=\"{SERIES_STROKE_WIDTH}\" points=");
        assert_eq!(svg.matches(&series_lines).count(), 2, "{svg}");
        // Every decade of both axes is labelled, the end ones included.
        for label in ["0.01", "0.1", "1", "10", "1e-3"] {
            assert!(
                svg.contains(&format!("\n{label}\n</text>")),
                "no tick {label}: {svg}"
            );
        }
    }
}
