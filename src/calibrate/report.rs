//! The calibration's outputs: a CSV table of every record's and zone's scores, and an SVG plot of
//! peak error and shape correlation against distance (centre zone and the other zones).

use super::fit::Score;
use plotters::prelude::*;
use std::io::Write;

pub const CSV_HEADER: &str = "distance_m,zone,measured_peak_bins,model_peak_bins,peak_error_bins,pearson_r,pearson_r_shifted,gain,ambient_counts";

pub fn write_csv(scores: &[Score], mut out: impl Write) -> std::io::Result<()> {
    writeln!(out, "{CSV_HEADER}")?;
    for s in scores {
        writeln!(
            out,
            "{:.4},{},{:.4},{:.4},{:.4},{:.5},{:.5},{:.6e},{:.3}",
            s.distance_m,
            s.zone,
            s.measured_peak_bins,
            s.model_peak_bins,
            s.peak_error_bins,
            s.pearson_r,
            s.pearson_r_shifted,
            s.gain,
            s.ambient
        )?;
    }
    Ok(())
}

#[derive(Debug, thiserror::Error)]
#[error("cannot draw the calibration plot: {0}")]
pub struct PlotError(String);

/// Two panels over distance: peak error (bins) and Pearson r, centre zone in blue, the other
/// eight zones in grey; dashed lines at the targets (+-0.1 bins, r = 0.99).
pub fn plot_svg(scores: &[Score], title: &str) -> Result<String, PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError(e.to_string());
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(title, ("sans-serif", 18))
            .map_err(|e| err(&e))?;
        let panels = root.split_evenly((2, 1));
        let max_d = scores
            .iter()
            .map(|s| s.distance_m)
            .fold(0.0, f64::max)
            .max(0.01);
        let blue = RGBColor(0, 114, 178);
        let grey = RGBColor(170, 170, 170);
        let orange = RGBColor(213, 94, 0);
        type Pick = fn(&Score) -> f64;
        let specs: [(&str, Pick, (f64, f64), f64); 2] = [
            (
                "peak error, model - measured (bins)",
                |s| s.peak_error_bins,
                (-1.0, 1.0),
                0.1,
            ),
            (
                "Pearson r around the peak",
                |s| s.pearson_r,
                (0.9, 1.0),
                0.99,
            ),
        ];
        for (panel, (label, pick, (y0, y1), target)) in panels.iter().zip(specs) {
            let mut chart = ChartBuilder::on(panel)
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..max_d * 1.02, y0..y1)
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc("plane distance (m)")
                .y_desc(label)
                .draw()
                .map_err(|e| err(&e))?;
            let clamp = |v: f64| v.clamp(y0, y1);
            chart
                .draw_series(
                    scores
                        .iter()
                        .filter(|s| s.zone != 4)
                        .map(|s| Circle::new((s.distance_m, clamp(pick(s))), 2, grey.filled())),
                )
                .map_err(|e| err(&e))?
                .label("other zones")
                .legend(move |(x, y)| Circle::new((x, y), 3, grey.filled()));
            let mut centre: Vec<(f64, f64)> = scores
                .iter()
                .filter(|s| s.zone == 4)
                .map(|s| (s.distance_m, clamp(pick(s))))
                .collect();
            centre.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(centre, blue.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label("centre zone")
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 15, y)], blue.stroke_width(2))
                });
            let lines: Vec<f64> = if y0 < 0.0 {
                vec![-target, target]
            } else {
                vec![target]
            };
            for t in lines {
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(0.0, t), (max_d * 1.02, t)],
                        6,
                        4,
                        orange.stroke_width(1),
                    ))
                    .map_err(|e| err(&e))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}
