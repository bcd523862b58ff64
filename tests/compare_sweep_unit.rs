//! `tprf compare --sweep` fitting the sensor unit across a histogram sweep whose truth is
//! known: a plane sweep rendered and sensed here through a TMF8820 whose bin width and zone
//! offsets differ from the preset's (the truth, hidden from the comparison), written as a
//! histogram capture; the binary, given only the preset, must recover them within their
//! standard errors.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
mod synthetic_tmf8820;

use tprf::capture::{FrameSource, HistogramWriter};
use tprf::render::{Method, RenderSettings, render};
use tprf::scene::template::{Override, parse_with_overrides};

fn repo_path(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The truth: the preset's bin width times this, its offsets plus this many bins.
const WIDTH_FACTOR: f64 = 1.02;
const OFFSET_SHIFT_BINS: f64 = 0.6;
/// The rendered plane's energy scale, for returns of a few thousand counts at the peak.
const SIGNAL_SCALE: f64 = 8.0;

fn true_sensor() -> (tprf::sensor::Sensor, f64, Vec<f64>, Vec<f64>) {
    synthetic_tmf8820::reference_sensor(WIDTH_FACTOR, OFFSET_SHIFT_BINS)
}

/// Render and sense the plane at each distance through the true sensor; write the capture.
fn synthetic_sweep(dir: &Path, distances: &[f64]) -> (PathBuf, f64, Vec<f64>) {
    let (mut sensor, width, offsets, mass) = true_sensor();
    let template = repo_path("scenes/tmf8820-plane.json");
    let text = std::fs::read_to_string(&template).unwrap();
    let bundle = dir.join("synthetic");
    let mut writer = HistogramWriter::create(&bundle, synthetic_tmf8820::header(), None).unwrap();
    for (k, &d) in distances.iter().enumerate() {
        let o = |pointer: &str, value: serde_json::Value| Override {
            pointer: pointer.into(),
            value,
        };
        // 1 mm of path per bin from just before the on-axis return to past the widest zone's.
        let overrides = [
            o("/eye/position/2", d.into()),
            o("/lights/0/position/2", d.into()),
            o(
                "/eye/bins",
                serde_json::json!({"start_m": 2.0 * d - 0.01, "width_m": 1e-3, "count": (0.9 * d / 1e-3) as usize + 20}),
            ),
        ];
        let scene = parse_with_overrides(&template, &text, &overrides).unwrap();
        // Seeds far from the comparison's own (the scene's seed plus the record's position).
        let settings = RenderSettings {
            samples: 65_536,
            seed: 1_000 + k as u64,
            max_bounces: 1,
            ..Default::default()
        };
        let (mut tprf, _) = render(&scene, Method::Path, &settings, &|_| {}).unwrap();
        for v in &mut tprf.total {
            *v *= SIGNAL_SCALE;
        }
        sensor.noise.seed = 7 + k as u64;
        let measured = sensor.sense(&tprf).unwrap();
        let zones: Vec<Vec<f64>> = measured.values.clone();
        assert!(
            zones[4].iter().copied().fold(0.0, f64::max) > 300.0,
            "the synthetic return is well above the noise"
        );
        let frame = synthetic_tmf8820::frame(
            zones,
            &mass,
            None,
            BTreeMap::from([("distance_m".to_string(), d)]),
        );
        writer.add_frame(&frame, FrameSource::default()).unwrap();
    }
    writer.finish().unwrap();
    (bundle, width, offsets)
}

#[test]
fn the_unit_hidden_in_a_synthetic_sweep_comes_back_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let distances: Vec<f64> = (0..8).map(|k| 0.12 + 0.04 * k as f64).collect();
    let (bundle, true_width, true_offsets) = synthetic_sweep(dir.path(), &distances);
    let sweep = dir.path().join("sweep.json");
    std::fs::write(
        &sweep,
        serde_json::json!({
            "description": "the synthetic plane sweep",
            "template": repo_path("scenes/tmf8820-plane.json"),
            "capture": bundle,
            "records": "all",
            "parameter": "distance_m",
            "overrides": [
                { "pointer": "/eye/position/2", "from": "distance_m", "scale": 1, "offset": 0 },
                { "pointer": "/lights/0/position/2", "from": "distance_m", "scale": 1, "offset": 0 }
            ],
            "pose": null
        })
        .to_string(),
    )
    .unwrap();
    let extra = [
        "--samples",
        "65536",
        "--unit-response",
        "reference",
        "--held-out",
        "far",
    ];
    let extra: Vec<&std::ffi::OsStr> = extra.iter().map(std::ffi::OsStr::new).collect();
    let (report, _) = synthetic_tmf8820::compare_sweep(&sweep, &dir.path().join("report"), &extra);
    let globals = report["sweep"]["global"].as_array().unwrap();
    let value = |name: &str| {
        let g = globals
            .iter()
            .find(|g| g["name"] == name)
            .unwrap_or_else(|| panic!("{name} in {globals:?}"));
        (
            g["value"].as_f64().unwrap(),
            g["std_error"].as_f64().unwrap(),
        )
    };
    // The truth is inside the model (its response is each record's reference), so the misfit
    // is the counts' Poisson noise and the render's: deviance per degree of freedom near 1.
    let deviance = synthetic_tmf8820::headline(&report, "deviance per dof");
    assert!(deviance < 1.5, "deviance per dof {deviance}");
    // Recovered within 4 standard errors (the fit's, scaled by its misfit), from a start 2%
    // and 0.6 bins away.
    let z = |(v, se): (f64, f64), truth: f64, what: &str| {
        assert!(se > 0.0 && se.is_finite(), "{what}: standard error {se}");
        let score = (v - truth) / se;
        assert!(
            score.abs() < 4.0,
            "{what}: {v} against {truth} (z {score:.2})"
        );
    };
    z(value("bin width"), true_width, "bin width");
    for (c, truth) in true_offsets.iter().enumerate() {
        z(
            value(&format!("offset, zone {}", c + 1)),
            *truth,
            &format!("zone {} offset", c + 1),
        );
    }
    for c in [0, 1, 2, 3, 5, 6, 7, 8] {
        z(
            value(&format!("time scale, zone {} / zone 5", c + 1)),
            1.0,
            &format!("zone {} time scale", c + 1),
        );
    }
    // The far half scored under the near half's fit: the model extrapolates in distance.
    let held = &report["sweep"]["held_out"];
    assert!(
        held["split"].as_str().unwrap().contains("at most"),
        "{held}"
    );
    let median_peak = held["summary"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["label"] == "all zones median |peak error|")
        .unwrap()["value"]
        .as_f64()
        .unwrap();
    assert!(
        median_peak < 0.1,
        "held-out median |peak error| {median_peak} bins"
    );
}
