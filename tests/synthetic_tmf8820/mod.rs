//! A TMF8820 for synthetic sweeps, shared by the tests that hide a truth in one: the preset with
//! its bin width and zone offsets moved, its light envelope the preset's sampled one on the
//! truth's bins (so a reference histogram of it is the same envelope on the bin scale), and the
//! capture header and frames such a sweep is written with, and a posed sweep over a plane.

// Each test that includes this module uses a part of it.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::Path;
use tprf::capture::{
    BinWidth, FrameSource, HistogramFrame, HistogramHeader, HistogramWriter, RecordParameters,
};
use tprf::compare::mounting::{compose, correction_matrix};
use tprf::render::{Method, RenderSettings, render};
use tprf::scene::template::{Override, parse_with_overrides, regeometry};
use tprf::sensor::Readout;
use tprf::sensor::light::{LightEnvelope, SampledEnvelope};

/// The truth's sensor: the preset's bin width times `width_factor`, its offsets plus
/// `offset_shift_bins`. Returns it, its width, its offsets and the envelope's masses.
pub fn reference_sensor(
    width_factor: f64,
    offset_shift_bins: f64,
) -> (tprf::sensor::Sensor, f64, Vec<f64>, Vec<f64>) {
    let mut sensor = tprf::sensor::load_sensor("tmf8820").unwrap().sensor;
    let LightEnvelope::Sampled(light) = &sensor.light else {
        panic!("the preset's light is sampled")
    };
    let mass = light.mass.clone();
    let Readout::Histogram {
        bin_width_s,
        zero_offset_bins,
        ..
    } = &mut sensor.readout
    else {
        panic!("the preset is a histogram sensor")
    };
    *bin_width_s *= width_factor;
    for o in zero_offset_bins.iter_mut() {
        *o += offset_shift_bins;
    }
    let (width, offsets) = (*bin_width_s, zero_offset_bins.clone());
    sensor.light = LightEnvelope::Sampled(SampledEnvelope::new(0.0, width, &mass).unwrap());
    (sensor, width, offsets, mass)
}

/// The header of a synthetic TMF8820 capture (9 zones of 128 bins, width uncalibrated).
pub fn header() -> HistogramHeader {
    HistogramHeader {
        resource: "test:synthetic".into(),
        sensor_model: "tmf8820".into(),
        bins: 128,
        bin_width: BinWidth::Uncalibrated,
        zones: 9,
        zone_grid: Some([3, 3]),
        reference: true,
        frames_requested: None,
    }
}

/// A frame of sensed zones with the envelope as its reference channel.
pub fn frame(
    zones: Vec<Vec<f64>>,
    mass: &[f64],
    pose: Option<[[f64; 4]; 4]>,
    values: BTreeMap<String, f64>,
) -> HistogramFrame {
    HistogramFrame {
        index: 0,
        acquired_utc: None,
        zones,
        reference: Some(mass.iter().map(|m| (m * 1e5).round()).collect()),
        on_chip: Vec::new(),
        temperature_c: None,
        parameters: RecordParameters { pose, values },
    }
}

/// The rendered plane's energy scale, for returns of a few thousand counts at the peak.
const SIGNAL_SCALE: f64 = 8.0;

/// The arm's reported pose of record k: the sensor looking down, tilted about its x and y,
/// turned about the vertical, at a height rising through the sweep.
pub fn arm_pose(k: usize) -> [[f64; 4]; 4] {
    let deg = |d: f64| d.to_radians() * 1e3;
    let tilt_x = [-15.0, -5.0, 5.0, 15.0][k % 4];
    let tilt_y = [-12.0, -4.0, 4.0, 12.0][k / 4];
    let yaw = 37.0 * k as f64;
    let height = 0.15 + 0.012 * k as f64;
    let place = correction_matrix([0.0, 0.0, deg(yaw)], [0.0, 0.0, height * 1e3]);
    let down = correction_matrix([deg(180.0), 0.0, 0.0], [0.0; 3]);
    let tilt = compose(
        &correction_matrix([deg(tilt_x), 0.0, 0.0], [0.0; 3]),
        &correction_matrix([0.0, deg(tilt_y), 0.0], [0.0; 3]),
    );
    compose(&compose(&place, &down), &tilt)
}

/// Write a capture at `bundle` of the preset TMF8820 (with its reference channel) over
/// scenes/tmf8820-plane.json's plane moved to height `plane_m`, one record per arm pose, the
/// sensor and its emitter at pose x `mounting`; the records carry the arm's poses. Renders are
/// seeded from `seed_base`.
pub fn write_posed_capture(
    bundle: &Path,
    poses: &[[[f64; 4]; 4]],
    mounting: &[[f64; 4]; 4],
    plane_m: f64,
    seed_base: u64,
) {
    let (mut sensor, _, _, mass) = reference_sensor(1.0, 0.0);
    let template = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/tmf8820-plane.json");
    let text = std::fs::read_to_string(&template).unwrap();
    let mut writer = HistogramWriter::create(bundle, header(), None).unwrap();
    for (k, &pose) in poses.iter().enumerate() {
        let eye = compose(&pose, mounting);
        let truth = regeometry(
            &template,
            &text,
            Some(&eye),
            &[0],
            &[("/shapes/0/corner/2".into(), plane_m)],
        )
        .unwrap();
        // A window from before the nearest return to past the farthest (1 mm bins).
        let window = Override {
            pointer: "/eye/bins".into(),
            value: serde_json::json!({"start_m": 0.2, "width_m": 1e-3, "count": 700}),
        };
        let scene = parse_with_overrides(&template, &truth, &[window]).unwrap();
        let settings = RenderSettings {
            samples: 65_536,
            seed: seed_base + k as u64,
            max_bounces: 1,
            ..Default::default()
        };
        let (mut tprf, _) = render(&scene, Method::Path, &settings, &|_| {}).unwrap();
        for v in &mut tprf.total {
            *v *= SIGNAL_SCALE;
        }
        sensor.noise.seed = seed_base + 7 + k as u64;
        let measured = sensor.sense(&tprf).unwrap();
        assert!(
            measured.values[4].iter().copied().fold(0.0, f64::max) > 300.0,
            "record {k}: the synthetic return is well above the noise"
        );
        let frame = frame(measured.values.clone(), &mass, Some(pose), BTreeMap::new());
        writer.add_frame(&frame, FrameSource::default()).unwrap();
    }
    writer.finish().unwrap();
}

/// `tprf compare --sweep SWEEP -o OUT` with `extra` arguments, as a process.
pub fn run_compare_sweep(
    sweep: &Path,
    out: &Path,
    extra: &[&std::ffi::OsStr],
) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_tprf"))
        .args(["compare", "--sweep"])
        .arg(sweep)
        .arg("-o")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// The same, asserted to succeed: its report.json and its stdout.
pub fn compare_sweep(
    sweep: &Path,
    out: &Path,
    extra: &[&std::ffi::OsStr],
) -> (serde_json::Value, String) {
    let run = run_compare_sweep(sweep, out, extra);
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    (report, stdout)
}

/// A headline figure of a report by its label.
pub fn headline(report: &serde_json::Value, label: &str) -> f64 {
    report["headline"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["label"] == label)
        .unwrap_or_else(|| panic!("{label} in the headline"))["value"]
        .as_f64()
        .unwrap()
}
