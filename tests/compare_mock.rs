//! The whole comparison (scene -> render -> sensor -> fit) against mock captures whose hidden
//! time offset, gain and background are known: 100 seeded scope captures from the mock rig
//! (driver, 8-bit codes and all) and 100 seeded histogram records from the TMF8820 sensor model.
//! The 95% intervals must cover the truth in 90-99 of 100 trials (a binomial(100, 0.95) lies in
//! 90..=99 with probability 0.99), the spread of the recovered offset must be within 1.5x the
//! Cramer-Rao bound of the noise model, and without noise the fit must return the truth (offset
//! within 1% of a bin, gain within 0.1%).
//!
//! The simulation the comparison renders uses the seed and sample count of the render that made
//! the mock's light (as its provenance records), so the trials test the fit, not the render's
//! own noise: the same paths, binned on each side's own grid.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;
use tprf::capture::MockRig;
use tprf::compare::expected::{expected_histograms, expected_scope};
use tprf::compare::nuisance::{NoiseModel, cramer_rao};
use tprf::compare::record::fine_histogram_sensor;
use tprf::compare::run::{
    CompareSettings, SceneTemplate, compare_histogram_record, compare_scope_record, scope_bins,
};
use tprf::device::scope::{Dialect, ScopeSettings, driver_for};
use tprf::device::transport::memory::MemoryTransport;
use tprf::mock::hardware::SCOPE_NOISE;
use tprf::mock::signal::Noise;
use tprf::mock::source::{DEFAULT_SCENE_JSON, DEFAULT_SCENE_NAME, MOCK_SAMPLES_PER_PIXEL};
use tprf::mock::{MockScope, MockSource};
use tprf::random::SampleRng;
use tprf::render::{Method, RenderSettings, render};
use tprf::sensor::{Readout, Sensor, load_sensor};

const TRIALS: u64 = 100;

/// A uniform number in [a, b) keyed by (trial, k): the injected unknowns of each trial.
fn uniform(trial: u64, k: u64, a: f64, b: f64) -> f64 {
    a + (b - a) * SampleRng::new(0xC0FFEE, trial, k).next_f64()
}

fn scope_sensor() -> Sensor {
    load_sensor("scope-photodiode").unwrap().sensor
}

fn scope_settings() -> CompareSettings {
    CompareSettings {
        samples: Some(MOCK_SAMPLES_PER_PIXEL),
        seed: Some(1),
        ..CompareSettings::default()
    }
}

fn plane_template() -> SceneTemplate<'static> {
    SceneTemplate {
        path: Path::new(DEFAULT_SCENE_NAME),
        text: DEFAULT_SCENE_JSON,
    }
}

/// Standard deviation of a sample.
fn sd(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// How many of the (estimate, half-width, truth) triples cover their truth.
fn covered(rows: &[(f64, f64, f64)]) -> usize {
    rows.iter()
        .filter(|(e, hw, t)| (e - t).abs() <= *hw)
        .count()
}

#[test]
fn scope_captures_from_the_mock_rig_recover_delay_gain_and_offset() {
    let base = MockSource::from_scene(None, 1).unwrap();
    let sensor = scope_sensor();
    let settings = scope_settings();
    let (mut delay, mut gain, mut offset) = (Vec::new(), Vec::new(), Vec::new());
    let mut shifts = Vec::new();
    let mut bound_sd = Vec::new();
    for trial in 0..TRIALS {
        let rig = MockRig {
            cable_delay_s: uniform(trial, 0, 1e-9, 4e-9),
            gain: uniform(trial, 1, 0.6, 1.4),
            offset_v: uniform(trial, 2, -5e-4, 5e-4),
        };
        let mut source = base.clone().with_rig(rig);
        source.seed = 1000 + trial;
        let scope = MockScope::new(Dialect::Rigol, Arc::new(source), 10_000);
        let mut driver = driver_for(Dialect::Rigol, MemoryTransport::new(scope, "mock::rigol"));
        driver.identify().unwrap();
        // 16 averages: a pulse well above the noise, as a user would record it.
        let mut scope_settings = ScopeSettings::time_of_flight(1, 16);
        scope_settings.vertical.volts_per_div = driver.read_volts_per_div(1).unwrap();
        driver.configure(&scope_settings).unwrap();
        let w = driver.acquire(1, Duration::from_secs(5)).unwrap();
        let volts: Vec<f64> = w.volts.iter().map(|&v| f64::from(v)).collect();
        let outcome = compare_scope_record(
            format!("trial {trial}"),
            BTreeMap::new(),
            "CH1".into(),
            &volts,
            w.t0_s,
            w.dt_s,
            plane_template(),
            &[],
            &sensor,
            &settings,
        )
        .unwrap();
        let fit = &outcome.fits[0];
        let hw = fit.half_widths_95();
        let dt = w.dt_s;
        delay.push((fit.shift_bins, hw[2], rig.cable_delay_s / dt));
        gain.push((fit.gain, hw[0], rig.gain));
        offset.push((fit.background, hw[1], rig.offset_v));
        shifts.push(fit.shift_bins - rig.cable_delay_s / dt);
        // The bound at the truth, for the noise of this scale and 16 averages.
        let sigma = SCOPE_NOISE.v_rms(scope_settings.vertical.volts_per_div) / 4.0;
        let bins = scope_bins(w.t0_s, dt, volts.len());
        let expected = expected_scope(&outcome.simulated.tprf, &sensor, &bins, 16).unwrap();
        let crb = cramer_rao(
            &expected.total[0],
            16,
            rig.gain,
            rig.offset_v,
            rig.cable_delay_s / dt,
            NoiseModel::Gaussian {
                sigma,
                sigma_dof: None,
            },
            true,
        )
        .unwrap();
        bound_sd.push(crb[2][2].sqrt());
    }
    let (cd, cg, co) = (covered(&delay), covered(&gain), covered(&offset));
    let spread = sd(&shifts);
    let bound = bound_sd.iter().sum::<f64>() / bound_sd.len() as f64;
    eprintln!(
        "scope: coverage delay {cd}, gain {cg}, offset {co} of {TRIALS}; offset spread {spread:.4} bins, Cramer-Rao {bound:.4} bins (ratio {:.3})",
        spread / bound
    );
    for (name, c) in [("delay", cd), ("gain", cg), ("offset", co)] {
        assert!(
            (90..=99).contains(&c),
            "{name}: {c} of {TRIALS} intervals cover the truth"
        );
    }
    assert!(spread <= 1.5 * bound, "spread {spread} vs bound {bound}");
}

#[test]
fn without_noise_a_scope_record_returns_its_delay_and_gain() {
    // The mock's analog signal sampled as its ADC would, but with no noise and no 8-bit codes.
    let rig = MockRig {
        cable_delay_s: 2.37e-9,
        gain: 0.8,
        offset_v: 3e-4,
    };
    let source = MockSource::from_scene(None, 1).unwrap().with_rig(rig);
    let (t0, dt, points) = (-10e-9, 1e-9, 60);
    let quiet = Noise {
        v_rms: 0.0,
        seed: 0,
        shot: 0,
    };
    let volts = source.signal.acquire(t0, dt, points, quiet, 1, true);
    // A flat baseline has no noise to estimate: add a known, tiny dither far below the signal.
    let dithered: Vec<f64> = volts
        .iter()
        .enumerate()
        .map(|(i, v)| v + 1e-9 * if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let outcome = compare_scope_record(
        "noise-free".into(),
        BTreeMap::new(),
        "CH1".into(),
        &dithered,
        t0,
        dt,
        plane_template(),
        &[],
        &scope_sensor(),
        &scope_settings(),
    )
    .unwrap();
    let fit = &outcome.fits[0];
    let truth = rig.cable_delay_s / dt;
    assert!(
        (fit.shift_bins - truth).abs() < 0.01,
        "{} vs {truth}",
        fit.shift_bins
    );
    assert!((fit.gain / rig.gain - 1.0).abs() < 1e-3, "{}", fit.gain);
    assert!((fit.background - rig.offset_v).abs() < 1e-3 * rig.offset_v.abs() + 1e-8);
}

/// The TMF8820 model as the truth: pile-up and afterpulsing off (the comparison's linear model
/// leaves them out), every zone's zero `offset` bins later, `gain` times the light, an ambient
/// floor.
fn truth_sensor(offset: f64, gain: f64, ambient_per_s: f64, seed: u64) -> Sensor {
    let mut s = load_sensor("tmf8820").unwrap().sensor;
    s.pulse_energy_j *= gain;
    s.ambient_electrons_per_s = ambient_per_s;
    s.noise.seed = seed;
    s.noise.shot = true;
    if let Readout::Histogram {
        zero_offset_bins,
        pile_up,
        afterpulse_probability,
        ..
    } = &mut s.readout
    {
        zero_offset_bins.iter_mut().for_each(|z| *z += offset);
        *pile_up = false;
        *afterpulse_probability = 0.0;
    }
    s
}

const TMF_SCENE: &str = include_str!("../scenes/tmf8820-plane.json");
const TMF_SAMPLES: u64 = 65_536;
const CENTRE: usize = 4;

fn tmf_template() -> SceneTemplate<'static> {
    SceneTemplate {
        path: Path::new("scenes/tmf8820-plane.json"),
        text: TMF_SCENE,
    }
}

fn tmf_settings() -> CompareSettings {
    CompareSettings {
        samples: Some(TMF_SAMPLES),
        seed: Some(1),
        ..CompareSettings::default()
    }
}

/// The scene rendered on its own bins with the comparison's seed and samples: the truth's light.
fn tmf_truth_render() -> tprf::tprf::Tprf {
    let scene = tprf::scene::parse(Path::new("scenes/tmf8820-plane.json"), TMF_SCENE).unwrap();
    let settings = RenderSettings {
        samples: TMF_SAMPLES,
        seed: 1,
        max_bounces: scene.defaults.max_bounces,
        ..RenderSettings::default()
    };
    render(&scene, Method::Path, &settings, &|_| {}).unwrap().0
}

/// The floor per bin the truth sensor adds: its expectation of a dark scene.
fn floor_of(sensor: &Sensor, bins: usize) -> f64 {
    let dark = vec![0.0; bins];
    let grid = tprf::tprf::TimeAxis::from_seconds(0.0, 1e-11, bins);
    let zones = vec![&dark[..]; 9];
    sensor.sense_bins(&zones, &grid, "zone").unwrap().expected[CENTRE][0]
}

#[test]
fn histogram_records_of_the_tmf8820_model_recover_offset_gain_and_floor() {
    let tprf = tmf_truth_render();
    let model = load_sensor("tmf8820").unwrap().sensor;
    let settings = tmf_settings();
    let (mut shift, mut gain, mut floor) = (Vec::new(), Vec::new(), Vec::new());
    let mut errors = Vec::new();
    let mut bound_sd = Vec::new();
    for trial in 0..TRIALS {
        let (o, g, a) = (
            uniform(trial, 0, -2.0, 2.0),
            uniform(trial, 1, 0.5, 2.0),
            uniform(trial, 2, 2e5, 2e6),
        );
        let mut truth = truth_sensor(o, g, a, 7000 + trial);
        // One zone sensed alone would change its noise keys: sense all nine, compare the centre.
        let record = truth.sense(&tprf).unwrap();
        let zones: Vec<Vec<f64>> = record.values.clone();
        let outcome = compare_histogram_record(
            format!("trial {trial}"),
            BTreeMap::new(),
            &zones,
            Some([3, 3]),
            true,
            tmf_template(),
            &[],
            &model,
            &settings,
        )
        .unwrap();
        let fit = &outcome.fits[CENTRE];
        let hw = fit.half_widths_95();
        truth.ambient_electrons_per_s = a;
        let b = floor_of(&truth, 128);
        shift.push((fit.shift_bins, hw[2], o));
        gain.push((fit.gain, hw[0], g));
        floor.push((fit.background, hw[1], b));
        errors.push(fit.shift_bins - o);
        let fine = fine_histogram_sensor(&model, settings.per_bin).unwrap();
        let expected =
            expected_histograms(&outcome.simulated.tprf, &fine, settings.per_bin).unwrap();
        let crb = cramer_rao(
            &expected.total[CENTRE],
            settings.per_bin,
            g,
            b,
            o,
            NoiseModel::Poisson,
            true,
        )
        .unwrap();
        bound_sd.push(crb[2][2].sqrt());
    }
    let (cs, cg, cf) = (covered(&shift), covered(&gain), covered(&floor));
    let spread = sd(&errors);
    let bound = bound_sd.iter().sum::<f64>() / bound_sd.len() as f64;
    eprintln!(
        "histogram: coverage offset {cs}, gain {cg}, floor {cf} of {TRIALS}; offset spread {spread:.4} bins, Cramer-Rao {bound:.4} bins (ratio {:.3})",
        spread / bound
    );
    for (name, c) in [("offset", cs), ("gain", cg), ("floor", cf)] {
        assert!(
            (90..=99).contains(&c),
            "{name}: {c} of {TRIALS} intervals cover the truth"
        );
    }
    assert!(spread <= 1.5 * bound, "spread {spread} vs bound {bound}");
}

#[test]
fn without_noise_a_histogram_record_returns_its_offset_and_gain() {
    let tprf = tmf_truth_render();
    let model = load_sensor("tmf8820").unwrap().sensor;
    let (o, g) = (0.637, 1.3);
    let mut truth = truth_sensor(o, g, 5e5, 1);
    truth.noise.shot = false;
    let record = truth.sense(&tprf).unwrap();
    let outcome = compare_histogram_record(
        "noise-free".into(),
        BTreeMap::new(),
        &record.expected,
        Some([3, 3]),
        true,
        tmf_template(),
        &[],
        &model,
        &tmf_settings(),
    )
    .unwrap();
    for (z, fit) in outcome.fits.iter().enumerate() {
        assert!(
            (fit.shift_bins - o).abs() < 0.01,
            "zone {z}: {} vs {o}",
            fit.shift_bins
        );
        assert!(
            (fit.gain / g - 1.0).abs() < 1e-3,
            "zone {z}: {} vs {g}",
            fit.gain
        );
    }
}
