//! One record beside its simulation, end to end: the scene template placed for the record and
//! its window cut to what the record can see, rendered, sensed onto the record's bins, every
//! channel fitted and scored into a [`RecordReport`].

use super::channel::{ChannelInput, compare_channel};
use super::expected::{Expected, RecordBins, expected_histograms, expected_scope, path_window_m};
use super::nuisance::{FitSettings, NoiseModel, NuisanceFit, baseline_sigma};
use super::record::{CompareError, fine_histogram_sensor};
use super::report::{RecordReport, ReportAxis};
use crate::render::{Method, RenderSettings, RenderStats, render};
use crate::scene::template::{Override, parse_with_overrides};
use crate::sensor::{Readout, Sensor};
use crate::tprf::Tprf;
use crate::units::SPEED_OF_LIGHT_M_PER_S;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// How records are simulated and fitted.
#[derive(Debug, Clone)]
pub struct CompareSettings {
    pub method: Method,
    /// Choose per scene: the cells solver where it can solve the scene, `method` otherwise.
    pub auto_method: bool,
    /// The cells solver's settings and the path tracer's depth cap; samples, seed and bounces
    /// come from the fields below.
    pub render: RenderSettings,
    /// Samples per pixel, seed and bounce layers; the scene file's own where None.
    pub samples: Option<u64>,
    pub seed: Option<u64>,
    pub max_bounces: Option<usize>,
    /// Added to the seed (given or the scene's): a sweep renders record k at seed + k, since
    /// one seed at every record would draw the same directions in scenes that only move or
    /// scale, and the render's noise would not average out over the sweep.
    pub seed_offset: u64,
    /// Fine bins per record bin (sub-bin offsets are read from these).
    pub per_bin: usize,
    pub fit: FitSettings,
}

impl Default for CompareSettings {
    fn default() -> Self {
        CompareSettings {
            method: Method::Path,
            auto_method: false,
            render: RenderSettings::default(),
            samples: None,
            seed: None,
            max_bounces: None,
            seed_offset: 0,
            per_bin: 16,
            fit: FitSettings::default(),
        }
    }
}

/// A scene file used as the template of every record.
#[derive(Debug, Clone, Copy)]
pub struct SceneTemplate<'a> {
    pub path: &'a Path,
    pub text: &'a str,
}

/// The render made for a record.
#[derive(Debug, Clone)]
pub struct Simulated {
    pub tprf: Tprf,
    pub stats: RenderStats,
    pub seconds: f64,
    pub scene_sha256: String,
    pub samples: u64,
    pub seed: u64,
    /// The optical path rendered, metres.
    pub window_m: (f64, f64),
    /// The method that rendered it (with `auto_method`, the one chosen for the scene).
    pub method: Method,
}

/// The record and every channel's fit.
#[derive(Debug, Clone)]
pub struct RecordOutcome {
    pub report: RecordReport,
    pub fits: Vec<NuisanceFit>,
    pub simulated: Simulated,
}

/// Render `template` with `overrides` for a record on `bins` seen through `sensor`: the eye's
/// window replaced by the optical path the record can see (at any offset the fit may try),
/// in bins as fine as the fit reads.
pub fn render_for_record(
    template: SceneTemplate,
    overrides: &[Override],
    sensor: &Sensor,
    bins: &RecordBins,
    settings: &CompareSettings,
) -> Result<Simulated, CompareError> {
    let (start_m, end_m) = path_window_m(sensor, bins, settings.fit.shift_range_bins);
    let width_m = bins.width_s * SPEED_OF_LIGHT_M_PER_S / settings.per_bin.max(1) as f64;
    let count = (((end_m - start_m) / width_m).ceil() as usize).max(1);
    let mut all = overrides.to_vec();
    all.push(Override {
        pointer: "/eye/bins".into(),
        value: serde_json::json!({ "start_m": start_m, "width_m": width_m, "count": count }),
    });
    let scene = parse_with_overrides(template.path, template.text, &all)?;
    let render_settings = RenderSettings {
        samples: settings.samples.unwrap_or(scene.defaults.samples),
        seed: settings
            .seed
            .unwrap_or(scene.defaults.seed)
            .wrapping_add(settings.seed_offset),
        max_bounces: settings.max_bounces.unwrap_or(scene.defaults.max_bounces),
        ..settings.render.clone()
    };
    let method = if settings.auto_method && crate::render::cells_supported(&scene).is_ok() {
        Method::Cells
    } else {
        settings.method
    };
    let began = Instant::now();
    let (tprf, stats) = render(&scene, method, &render_settings, &|_| {})?;
    Ok(Simulated {
        tprf,
        stats,
        seconds: began.elapsed().as_secs_f64(),
        scene_sha256: scene.sha256.clone(),
        samples: render_settings.samples,
        seed: render_settings.seed,
        window_m: (start_m, start_m + count as f64 * width_m),
        method,
    })
}

/// Fit every channel of a record against `expected`.
#[allow(clippy::too_many_arguments)]
fn fit_channels(
    label: String,
    parameters: BTreeMap<String, f64>,
    measured: &[Vec<f64>],
    names: &[String],
    grid: Option<[usize; 2]>,
    axis: ReportAxis,
    unit: &str,
    expected: &Expected,
    noise: &[NoiseModel],
    settings: &FitSettings,
) -> Result<(RecordReport, Vec<NuisanceFit>), CompareError> {
    let mut channels = Vec::with_capacity(measured.len());
    let mut fits = Vec::with_capacity(measured.len());
    for (c, values) in measured.iter().enumerate() {
        let input = ChannelInput {
            name: names[c].clone(),
            grid_position: grid.map(|[_, columns]| [c / columns, c % columns]),
            axis,
            unit,
            measured: values,
            layer_names: &expected.layer_names,
            layers: &expected.layers[c],
            total: &expected.total[c],
            per_bin: expected.per_bin,
            noise: noise[c],
            render_relative_error: expected.relative_std_error[c],
        };
        let outcome = compare_channel(&input, settings)
            .map_err(|source| CompareError::Fit { channel: c, source })?;
        channels.push(outcome.report);
        fits.push(outcome.fit);
    }
    Ok((
        RecordReport {
            label,
            parameters,
            channels,
        },
        fits,
    ))
}

/// A histogram record (`zones[z][bin]` counts) against its simulation through `sensor` (a
/// histogram readout whose bin width is the record's; `calibrated` false when that width was
/// assumed rather than reported). Poisson noise. `grid` lays zones out as (rows, columns).
#[allow(clippy::too_many_arguments)]
pub fn compare_histogram_record(
    label: String,
    parameters: BTreeMap<String, f64>,
    zones: &[Vec<f64>],
    grid: Option<[usize; 2]>,
    calibrated: bool,
    template: SceneTemplate,
    overrides: &[Override],
    sensor: &Sensor,
    settings: &CompareSettings,
) -> Result<RecordOutcome, CompareError> {
    let Readout::Histogram {
        start_s,
        bin_width_s,
        bins,
        ..
    } = sensor.readout
    else {
        return Err(CompareError::NotHistogram("another kind of readout"));
    };
    if let Some(z) = zones.iter().position(|z| z.len() != bins) {
        return Err(CompareError::Record(format!(
            "zone {} has {} bins; the sensor reads {bins}",
            z + 1,
            zones[z].len()
        )));
    }
    let record_bins = RecordBins {
        start_s,
        width_s: bin_width_s,
        bins,
    };
    let simulated = render_for_record(template, overrides, sensor, &record_bins, settings)?;
    if simulated.tprf.pixels.count() != zones.len() {
        return Err(CompareError::ChannelCount {
            measured: zones.len(),
            simulated: simulated.tprf.pixels.count(),
        });
    }
    let fine = fine_histogram_sensor(sensor, settings.per_bin)?;
    let expected = expected_histograms(&simulated.tprf, &fine, settings.per_bin)?;
    let names: Vec<String> = (1..=zones.len()).map(|z| format!("zone {z}")).collect();
    let axis = ReportAxis {
        start_s,
        width_s: bin_width_s,
        calibrated,
    };
    let noise = vec![NoiseModel::Poisson; zones.len()];
    let (report, fits) = fit_channels(
        label,
        parameters,
        zones,
        &names,
        grid,
        axis,
        "counts",
        &expected,
        &noise,
        &settings.fit,
    )?;
    Ok(RecordOutcome {
        report,
        fits,
        simulated,
    })
}

/// The record bins a scope's samples fill: sample i is centred on `t0 + i dt`.
pub fn scope_bins(t0_s: f64, dt_s: f64, points: usize) -> RecordBins {
    RecordBins {
        start_s: t0_s - 0.5 * dt_s,
        width_s: dt_s,
        bins: points,
    }
}

/// The samples of a scope record that no admissible offset lets the simulated light reach:
/// its baseline, from which the noise level is estimated.
fn baseline<'a>(volts: &'a [f64], expected: &[f64], per_bin: usize, shift: (f64, f64)) -> Vec<f64> {
    let peak = expected.iter().copied().fold(0.0, f64::max);
    let lit = |v: &f64| *v > 1e-3 * peak;
    let (Some(first), Some(last)) = (
        expected.iter().position(lit),
        expected.iter().rposition(lit),
    ) else {
        return volts.to_vec();
    };
    let first = (first / per_bin) as f64 + shift.0 - 1.0;
    let last = (last / per_bin) as f64 + shift.1 + 1.0;
    volts
        .iter()
        .enumerate()
        .filter(|&(i, _)| (i as f64) < first || (i as f64) > last)
        .map(|(_, &v): (usize, &'a f64)| v)
        .collect()
}

/// Fewest baseline samples the noise level is estimated from.
pub const MIN_BASELINE_SAMPLES: usize = 8;

/// A scope record (volts, sample i centred on `t0 + i dt`) against its simulation through
/// `sensor`'s analog front end. Gaussian noise, its level estimated from the record's own
/// baseline (the samples no admissible offset lets the light reach).
#[allow(clippy::too_many_arguments)]
pub fn compare_scope_record(
    label: String,
    parameters: BTreeMap<String, f64>,
    channel_name: String,
    volts: &[f64],
    t0_s: f64,
    dt_s: f64,
    template: SceneTemplate,
    overrides: &[Override],
    sensor: &Sensor,
    settings: &CompareSettings,
) -> Result<RecordOutcome, CompareError> {
    let record_bins = scope_bins(t0_s, dt_s, volts.len());
    let simulated = render_for_record(template, overrides, sensor, &record_bins, settings)?;
    let expected = expected_scope(&simulated.tprf, sensor, &record_bins, settings.per_bin)?;
    let quiet = baseline(
        volts,
        &expected.total[0],
        settings.per_bin,
        settings.fit.shift_range_bins,
    );
    if quiet.len() < MIN_BASELINE_SAMPLES {
        return Err(CompareError::Record(format!(
            "only {} of the record's {} samples lie where the simulated light cannot reach at any offset in {:?} bins; at least {MIN_BASELINE_SAMPLES} are needed to estimate the noise: record a longer window or narrow the offset range",
            quiet.len(),
            volts.len(),
            settings.fit.shift_range_bins
        )));
    }
    let (sigma, dof) = baseline_sigma(&quiet)
        .ok_or_else(|| CompareError::Record("the record's baseline is not finite".to_string()))?;
    if !(sigma > 0.0) {
        return Err(CompareError::Record(
            "the record's baseline has no noise at all (a flat or clipped trace): its noise level cannot be estimated".into(),
        ));
    }
    let noise = [NoiseModel::Gaussian {
        sigma,
        sigma_dof: Some(dof),
    }];
    let axis = ReportAxis {
        start_s: record_bins.start_s,
        width_s: dt_s,
        calibrated: true,
    };
    let (report, fits) = fit_channels(
        label,
        parameters,
        &[volts.to_vec()],
        &[channel_name],
        None,
        axis,
        "V",
        &expected,
        &noise,
        &settings.fit,
    )?;
    Ok(RecordOutcome {
        report,
        fits,
        simulated,
    })
}
