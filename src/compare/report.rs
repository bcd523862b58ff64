//! What a comparison found, as plain data: the record `report.json` holds and `report.html`
//! draws. Everything here is numbers and labels already computed (no I/O, no fitting); the
//! comparison fills it in and the report writers only present it.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The version of `report.json`'s layout; bumped when a field changes meaning or goes away.
pub const REPORT_FORMAT_VERSION: u32 = 1;

/// One comparison: a capture (one record or a sweep of them) beside its simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareReport {
    pub format: String,
    pub format_version: u32,
    pub tool_version: String,
    pub title: String,
    pub provenance: ReportProvenance,
    /// The headline figures the stdout summary prints, in order, as (label, value, unit).
    pub headline: Vec<HeadlineFigure>,
    /// One entry per compared record (a single capture has one).
    pub records: Vec<RecordReport>,
    /// Present when several records were compared as a sweep of one parameter.
    pub sweep: Option<SweepReport>,
    /// Whatever should make a reader careful, collected from every fit and the simulation.
    pub warnings: Vec<String>,
}

/// Where the numbers came from, so a report can be reproduced and its inputs recognised.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportProvenance {
    pub capture_path: String,
    /// SHA-256 of the capture's manifest (which lists the hash of every data file).
    pub capture_sha256: String,
    /// "histogram" or "scope".
    pub capture_kind: String,
    pub scene_path: String,
    pub scene_sha256: String,
    /// The sensor model the simulation went through (a preset name or a file).
    pub sensor: String,
    /// "path" or "cells".
    pub method: String,
    /// The render's effort as a user would repeat it, e.g. "65536 samples, seed 0" or
    /// "cell size 0.125 m, eye grid 64".
    pub effort: String,
    /// The render's own error carried into the comparison, e.g. "relative standard error of the
    /// window total 0.02%".
    pub render_error: String,
    /// What the render left out (its `left_out` note).
    pub left_out: String,
    /// "Poisson deviance" or "Gaussian, sigma from the baseline".
    pub noise_model: String,
    pub render_seconds: f64,
    pub compare_seconds: f64,
    pub created_utc: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadlineFigure {
    pub label: String,
    pub value: f64,
    pub unit: String,
}

/// One record (a histogram frame, a scope shot) and every channel of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordReport {
    /// "record 17", "shot 3".
    pub label: String,
    /// The scene parameters this record was simulated at (e.g. "distance_m" -> 0.2).
    pub parameters: BTreeMap<String, f64>,
    pub channels: Vec<ChannelReport>,
}

/// One channel (a zone, a scope input) of one record: the curves and what the fit made of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelReport {
    /// "zone 5", "CH1".
    pub name: String,
    /// Where the channel sits in a grid of small multiples (row, column), 0-based; None for a
    /// single channel.
    pub grid_position: Option<[usize; 2]>,
    /// The measured axis: bin i covers [start + i width, start + (i + 1) width).
    pub axis: ReportAxis,
    /// "counts" or "V".
    pub unit: String,
    pub measured: Vec<f64>,
    /// The simulation after the fitted gain, floor and offset, on the measured bins.
    pub fitted: Vec<f64>,
    /// Per-bin residual in standard deviations of the noise model: the signed deviance residual
    /// for counts, (measured - fitted) / sigma for volts.
    pub residual: Vec<f64>,
    /// The fitted simulation split by bounce (gain and offset applied to each, floor apart), on
    /// the measured bins: `fitted` = floor + the sum of these.
    pub layers: Vec<NamedCurve>,
    /// The fitted floor, in `unit` per bin.
    pub floor: f64,
    /// Fitted parameters with their uncertainties.
    pub parameters: Vec<FittedParameter>,
    pub metrics: ChannelMetrics,
    /// Share of the measured signal above the floor each layer explains, per time window.
    pub layer_shares: Vec<LayerShare>,
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReportAxis {
    pub start_s: f64,
    pub width_s: f64,
    /// False when the instrument did not report its bin width and the one used was assumed or
    /// fitted (then times are only as good as that width).
    pub calibrated: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedCurve {
    pub name: String,
    pub values: Vec<f64>,
}

/// A fitted number: its estimate, one standard error, and the 95% interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParameter {
    pub name: String,
    pub value: f64,
    pub std_error: f64,
    pub ci95: [f64; 2],
    pub unit: String,
}

/// The agreement figures of one channel (see `compare::metrics::Agreement`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChannelMetrics {
    pub rmse: f64,
    pub nrmse: f64,
    pub pearson_r: f64,
    /// Deviance (counts) or chi-square (volts) per degree of freedom.
    pub goodness_per_dof: f64,
    pub dof: usize,
    pub peak_error_bins: f64,
    pub peak_error_ps: f64,
    pub peak_error_path_mm: f64,
    pub emd_bins: f64,
}

/// The share of the measured signal above the floor that each layer explains in one window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerShare {
    /// The window, seconds on the measured axis.
    pub window_s: [f64; 2],
    /// (layer name, share) in layer order.
    pub shares: Vec<(String, f64)>,
}

/// Several records compared as one sweep: each metric against the swept parameter, and the
/// parameters that belong to the session or the sensor unit, fitted once across the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    /// The swept parameter's name and unit, e.g. ("distance_m", "m").
    pub parameter: String,
    pub parameter_unit: String,
    /// One row per record per channel.
    pub rows: Vec<SweepRow>,
    /// Parameters fitted once across the sweep (bin width, per-zone offsets, ...).
    pub global: Vec<FittedParameter>,
    /// Summary figures over the sweep, in-sample, e.g. "centre zone median |peak error|".
    pub summary: Vec<HeadlineFigure>,
    /// Figures scored on records the global fit did not see, when asked for.
    pub held_out: Option<HeldOutReport>,
    /// Records outside the scored range reported apart (e.g. the near, piled-up records).
    pub apart: Vec<HeadlineFigure>,
    /// The geometry fitted across a posed sweep (its directions, fitted and held), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geometry: Option<GeometryReport>,
}

/// How a sweep's geometry parameters were split into directions it fits and directions it holds
/// (see `compare::observability`); the parameters' own values are in the sweep's `global`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeometryReport {
    /// Names of the parameters, in the order of every direction's vector.
    pub parameters: Vec<String>,
    pub fitted: Vec<GeometryDirection>,
    pub held: Vec<GeometryDirection>,
}

/// A unit direction in geometry-parameter space; for a fitted one, the last pass's step along
/// it and that step's standard error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeometryDirection {
    pub vector: Vec<f64>,
    /// Share of its effect on arrival times the unit's parameters cannot absorb.
    pub retained: f64,
    pub rms_effect_path_mm: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std_error: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    pub record: String,
    pub value: f64,
    pub channel: String,
    pub metrics: ChannelMetrics,
    pub gain: f64,
    pub floor: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeldOutReport {
    /// How the records were split, e.g. "fitted on 0.10-0.25 m, scored on 0.25-0.40 m".
    pub split: String,
    pub global: Vec<FittedParameter>,
    pub summary: Vec<HeadlineFigure>,
}

impl CompareReport {
    /// An empty report with the format fields set.
    pub fn new(title: String, provenance: ReportProvenance) -> Self {
        CompareReport {
            format: "tprf-compare-report".into(),
            format_version: REPORT_FORMAT_VERSION,
            tool_version: env!("CARGO_PKG_VERSION").into(),
            title,
            provenance,
            headline: Vec::new(),
            records: Vec::new(),
            sweep: None,
            warnings: Vec::new(),
        }
    }
}
