//! The calibration's outputs: a CSV table of every record's and zone's scores, an SVG plot of
//! peak error and shape correlation against distance (centre zone and the other zones), and the
//! comparison report's data (`compare::report`) of the sweep.

use super::sweep::{Judged, Outcome};
use crate::compare::metrics::sub_bin_peak;
use crate::compare::report::{
    CompareReport, HeadlineFigure, HeldOutReport, NamedCurve, RecordReport, ReportAxis,
    ReportProvenance, SweepReport, SweepRow,
};
use crate::compare::sweep::{ChannelScore, SweepRecord};
pub use crate::compare::unit_report::global_parameters;
use crate::compare::unit_report::{self, FigureNames, channel_report, held_out_report};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::io::Write;

/// One record's and zone's scores, as the table and the plot show them.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    pub distance_m: f64,
    pub zone: usize,
    pub measured_peak_bins: f64,
    pub model_peak_bins: f64,
    pub peak_error_bins: f64,
    pub pearson_r: f64,
    pub gain: f64,
    pub floor: f64,
}

/// The table rows of scored records (`records` gives each distance's counts).
pub fn table(scores: &[(f64, Vec<ChannelScore>)], records: &[&SweepRecord]) -> Vec<Score> {
    scores
        .iter()
        .flat_map(|(d, channels)| {
            let record = records.iter().find(|r| r.value == *d);
            channels.iter().map(move |s| {
                let measured =
                    record.map_or(f64::NAN, |r| sub_bin_peak(&r.channels[s.channel].measured));
                Score {
                    distance_m: *d,
                    zone: s.channel,
                    measured_peak_bins: measured,
                    model_peak_bins: sub_bin_peak(&s.model),
                    peak_error_bins: s.metrics.peak_error_bins,
                    pearson_r: s.metrics.pearson_r,
                    gain: s.gain,
                    floor: s.floor,
                }
            })
        })
        .collect()
}

pub const CSV_HEADER: &str = "distance_m,zone,measured_peak_bins,model_peak_bins,peak_error_bins,pearson_r,gain,floor_counts";

pub fn write_csv(scores: &[Score], mut out: impl Write) -> std::io::Result<()> {
    writeln!(out, "{CSV_HEADER}")?;
    for s in scores {
        writeln!(
            out,
            "{:.4},{},{:.4},{:.4},{:.4},{:.5},{:.6e},{:.3}",
            s.distance_m,
            s.zone,
            s.measured_peak_bins,
            s.model_peak_bins,
            s.peak_error_bins,
            s.pearson_r,
            s.gain,
            s.floor
        )?;
    }
    Ok(())
}

#[derive(Debug, thiserror::Error)]
#[error("cannot draw the calibration plot: {0}")]
pub struct PlotError(String);

/// Two panels over distance: peak error (bins) and Pearson r, centre zone in blue, the other
/// eight zones in grey; dashed lines at the targets (+-0.05 bins, r = 0.998).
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
                (-0.5, 0.5),
                0.05,
            ),
            (
                "Pearson r over the return",
                |s| s.pearson_r,
                (0.95, 1.0),
                0.998,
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

/// The calibration's headline names: zone 4 (the centre of the 3 x 3 grid) apart, all zones.
fn names() -> FigureNames {
    FigureNames {
        apart: Some((4, "centre zone".into())),
        all: "all zones".into(),
        channel: |c| format!("channel {c}"),
    }
}

/// The headline figures of scores: centre zone (4) and all zones.
pub fn summary_figures(scores: &[(f64, Vec<ChannelScore>)]) -> Vec<HeadlineFigure> {
    unit_report::summary_figures(scores, &names())
}

fn held_out(judged: &Judged, split: String) -> HeldOutReport {
    held_out_report(judged, split, &names())
}

/// One record's channels in the report's shape: curves, fit, residuals, parameters.
fn record_report(record: &SweepRecord, scores: &[ChannelScore], bin_width_s: f64) -> RecordReport {
    let channels = scores
        .iter()
        .map(|s| {
            channel_report(
                record,
                s,
                format!("zone {}", s.channel),
                Some([s.channel / 3, s.channel % 3]),
                ReportAxis {
                    start_s: 0.0,
                    width_s: bin_width_s,
                    calibrated: false,
                },
                vec![NamedCurve {
                    name: "bounce 1 (the plane)".into(),
                    values: s.model.iter().map(|m| m - s.floor).collect(),
                }],
            )
        })
        .collect();
    RecordReport {
        label: record.label.clone(),
        parameters: BTreeMap::from([("distance_m".to_string(), record.value)]),
        channels,
    }
}

/// The sweep as `report.json` holds it: every in-range row, the globals, the in-sample and
/// held-out figures, the near records apart, and the records at `shown_m` in full.
pub fn compare_report(
    outcome: &Outcome,
    provenance: ReportProvenance,
    shown_m: &[f64],
) -> CompareReport {
    let fit = &outcome.in_sample.fit;
    let mut report = CompareReport::new(
        "TMF8820 plane sweep: rendered plane through the sensor model against the measurement"
            .into(),
        provenance,
    );
    let records: Vec<&SweepRecord> = outcome.rendered.iter().map(|r| &r.record).collect();
    let rows = outcome
        .in_sample
        .scores
        .iter()
        .flat_map(|(d, channels)| {
            let label = records
                .iter()
                .find(|r| r.value == *d)
                .map_or(String::new(), |r| r.label.clone());
            channels.iter().map(move |s| SweepRow {
                record: label.clone(),
                value: *d,
                channel: format!("zone {}", s.channel),
                metrics: s.metrics,
                gain: s.gain,
                floor: s.floor,
            })
        })
        .collect();
    let summary = summary_figures(&outcome.in_sample.scores);
    report.headline = summary.clone();
    let mut apart = summary_figures(&outcome.near);
    for f in &mut apart {
        f.label = format!("below the range (pile-up): {}", f.label);
    }
    report.sweep = Some(SweepReport {
        parameter: "distance_m".into(),
        parameter_unit: "m".into(),
        rows,
        global: global_parameters(fit),
        summary,
        held_out: Some(held_out(
            &outcome.alternate,
            "records sorted by distance: ranks 0, 2, 4, ... fitted, ranks 1, 3, 5, ... scored"
                .into(),
        )),
        apart,
        geometry: None,
    });
    for &d in shown_m {
        let nearest = outcome
            .in_sample
            .scores
            .iter()
            .min_by(|a, b| (a.0 - d).abs().total_cmp(&(b.0 - d).abs()));
        if let Some((value, scores)) = nearest
            && let Some(record) = records.iter().find(|r| r.value == *value)
        {
            report
                .records
                .push(record_report(record, scores, fit.globals.bin_width_s));
        }
    }
    report.warnings = fit.warnings.clone();
    report
}
