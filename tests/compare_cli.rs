//! `tprf compare` through the real binary: the README's main job on the built-in defaults, a
//! histogram capture imported from the real TMF8820 data, a sweep, and refusals that name the
//! file and record at fault.

mod common;

use common::repo_path;
use std::path::Path;
use std::process::{Command, Output};

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn report(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("report.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn the_main_job_records_compares_and_recovers_what_the_mock_rig_hid() {
    let dir = tempfile::tempdir().unwrap();
    let out = tprf()
        .args(["compare", "-o"])
        .arg(dir.path())
        .output()
        .unwrap();
    ok(&out);
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(
        html.contains("<svg") && !html.contains("http"),
        "a self-contained report"
    );
    let r = report(dir.path());
    assert_eq!(r["provenance"]["capture_kind"], "scope");
    let fit = &r["records"][0]["channels"][0]["parameters"];
    let find = |name: &str, unit: &str| {
        fit.as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name && p["unit"] == unit)
            .unwrap_or_else(|| panic!("{name} [{unit}] in {fit}"))
            .clone()
    };
    // What the built-in rig hides (src/cli/compare.rs BUILT_IN_RIG): 2.7 ns, gain 0.85, 0.4 mV.
    // The seeded capture is one draw: each fit is within 4 of its own standard errors (the
    // coverage of the 95% intervals is tests/compare_mock.rs's; this checks the command).
    let within = |p: &serde_json::Value, truth: f64| {
        let (v, se) = (
            p["value"].as_f64().unwrap(),
            p["std_error"].as_f64().unwrap(),
        );
        assert!(se > 0.0 && (v - truth).abs() < 4.0 * se, "{p} vs {truth}");
    };
    within(&find("delay", "ps"), 2700.0);
    within(&find("gain", "measured / simulated"), 0.85);
    within(&find("floor", "V per bin"), 4e-4);
    // The summary on stdout prints the report's headline figures.
    let stdout = String::from_utf8_lossy(&out.stdout);
    let r_value = r["headline"][0]["value"].as_f64().unwrap();
    assert!(stdout.contains(&format!("{r_value:.6}")), "{stdout}");
    assert!(stdout.contains("report.html"), "{stdout}");
}

/// The real TMF8820 sweep imported into a bundle (4 of its records, to stay quick).
fn imported_sweep(dir: &Path) -> std::path::PathBuf {
    let bundle = dir.join("tmf8820-plane-sweep");
    let out = tprf()
        .args(["import", "tmf8820-json"])
        .arg(repo_path(
            "captures/tmf8820-plane-distance/distance_data.json",
        ))
        .arg("-o")
        .arg(&bundle)
        .output()
        .unwrap();
    ok(&out);
    bundle
}

/// A sweep file over `records` of the imported plane sweep, the plane scene moved to each
/// record's distance.
fn plane_sweep_file(
    dir: &Path,
    bundle: &Path,
    records: &[u32],
    scored_apart: &[u32],
) -> std::path::PathBuf {
    let sweep = dir.join("sweep.json");
    let mut text = serde_json::json!({
        "description": "records of the plane sweep",
        "template": repo_path("scenes/tmf8820-plane.json"),
        "capture": bundle,
        "records": records,
        "parameter": "distance_m",
        "overrides": [
            { "pointer": "/eye/position/2", "from": "distance_m", "scale": 1, "offset": 0 },
            { "pointer": "/lights/0/position/2", "from": "distance_m", "scale": 1, "offset": 0 }
        ],
        "pose": null
    });
    if !scored_apart.is_empty() {
        text["scored_apart"] = scored_apart.into();
    }
    std::fs::write(&sweep, text.to_string()).unwrap();
    sweep
}

#[test]
fn the_sensor_unit_is_fitted_once_across_a_real_tmf8820_sweep_and_scored_held_out() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = imported_sweep(dir.path());
    // Twelve records from 0.10 to 0.40 m (records 39, 50, ..., 149 and 159 of the file).
    let records: Vec<u32> = (0..11).map(|k| 39 + 11 * k).chain([159]).collect();
    // Two records nearer than 0.1 m (pile-up) scored under the unit, not fitted.
    let sweep = plane_sweep_file(dir.path(), &bundle, &records, &[10, 25]);
    let report_dir = dir.path().join("report");
    let out = tprf()
        .args(["compare", "--sweep"])
        .arg(&sweep)
        .arg("-o")
        .arg(&report_dir)
        .args(["--samples", "16384"])
        .output()
        .unwrap();
    ok(&out);
    let r = report(&report_dir);
    let s = &r["sweep"];
    let rows = s["rows"].as_array().unwrap();
    assert_eq!(rows.len(), (12 + 2) * 9);
    let apart_rows = rows
        .iter()
        .filter(|row| row["record"].as_str().unwrap().ends_with("(scored apart)"))
        .count();
    assert_eq!(apart_rows, 2 * 9);
    let apart = s["apart"].as_array().unwrap();
    assert!(
        apart
            .iter()
            .any(|f| f["label"] == "scored apart (2 records): all zones median |peak error|"),
        "{apart:?}"
    );
    // The unit's parameters, fitted once: the bin width near the preset's 94.9 ps (it was
    // calibrated on the same data), with a standard error.
    let globals = s["global"].as_array().unwrap();
    let width = globals.iter().find(|g| g["name"] == "bin width").unwrap();
    let (w, se) = (
        width["value"].as_f64().unwrap(),
        width["std_error"].as_f64().unwrap(),
    );
    assert!(se > 0.0 && (80e-12..110e-12).contains(&w), "{width}");
    assert!(
        globals.iter().any(|g| g["name"] == "ln cycles"),
        "pile-up fitted"
    );
    // Scored held out: every other record by distance fitted, the rest scored.
    let held = &s["held_out"];
    assert!(
        held["split"].as_str().unwrap().contains("ranks 1, 3, 5"),
        "{held}"
    );
    let figure = |list: &serde_json::Value, label: &str| {
        list.as_array()
            .unwrap()
            .iter()
            .find(|f| f["label"] == label)
            .unwrap_or_else(|| panic!("{label} in {list}"))["value"]
            .as_f64()
            .unwrap()
    };
    // The real returns explained to a tenth of a bin at the centre, in sample and held out
    // (tprf calibrate gets 0.03 bins over all 121 records).
    for list in [&s["summary"], &held["summary"]] {
        assert!(
            figure(list, "centre zone (zone 5) median |peak error|") < 0.1,
            "{list}"
        );
        assert!(
            figure(
                list,
                "centre zone (zone 5) median Pearson r over the return"
            ) > 0.99,
            "{list}"
        );
    }
    // Three records in full (nearest, middle, farthest), each zone's bounce 1 under the fit.
    let shown = r["records"].as_array().unwrap();
    assert_eq!(shown.len(), 3);
    let zone = &shown[0]["channels"][4];
    assert_eq!(zone["name"], "zone 5");
    assert!(
        zone["layers"][0]["name"]
            .as_str()
            .unwrap()
            .starts_with("bounce 1"),
        "{zone}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("fitted bin width") && stdout.contains("held out (alternate)"),
        "{stdout}"
    );
}

#[test]
fn a_sweep_of_real_tmf8820_records_is_tabulated_against_distance() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = imported_sweep(dir.path());
    let sweep = plane_sweep_file(dir.path(), &bundle, &[60, 100, 140, 159], &[]);
    let report_dir = dir.path().join("report");
    let out = tprf()
        .args(["compare", "--sweep"])
        .arg(&sweep)
        .arg("-o")
        .arg(&report_dir)
        .args(["--samples", "16384", "--per-record"])
        .output()
        .unwrap();
    ok(&out);
    let r = report(&report_dir);
    let rows = r["sweep"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4 * 9, "four records of nine zones");
    // The rows carry each record's distance, and the model explains the real returns: the
    // centre zone's peak within half a bin and r above 0.95 with the preset's mean envelope
    // (the unit's timing fitted once is tprf calibrate's, with tighter figures).
    for row in rows.iter().filter(|row| row["channel"] == "zone 5") {
        let d = row["value"].as_f64().unwrap();
        assert!((0.1..=0.4).contains(&d), "{row}");
        let m = &row["metrics"];
        assert!(m["peak_error_bins"].as_f64().unwrap().abs() < 0.5, "{row}");
        assert!(m["pearson_r"].as_f64().unwrap() > 0.95, "{row}");
    }
}

#[test]
fn a_capture_against_a_scene_with_other_zones_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = imported_sweep(dir.path());
    // The one-pixel plane scene cannot explain nine zones.
    let out = tprf()
        .args(["compare", "--capture"])
        .arg(&bundle)
        .arg("--scene")
        .arg(repo_path("scenes/plane.json"))
        .arg("-o")
        .arg(dir.path().join("report"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("tmf8820-plane-sweep") && err.contains("frame 1") && err.contains("9"),
        "{err}"
    );
}

#[test]
fn a_real_capture_without_a_scene_and_a_missing_sweep_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = imported_sweep(dir.path());
    let out = tprf()
        .args(["compare", "--capture"])
        .arg(&bundle)
        .arg("-o")
        .arg(dir.path().join("report"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--scene"));
    let out = tprf()
        .args(["compare", "--sweep"])
        .arg(dir.path().join("no-such-sweep.json"))
        .arg("-o")
        .arg(dir.path().join("report"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-sweep.json"));
}

#[test]
fn calibrate_reads_the_records_with_the_importers_parser_and_locates_a_bad_one() {
    // Eight zones where the TMF8820 has nine: refused at the record's line, column and field.
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        repo_path("captures/tmf8820-plane-distance/zone_spec.json"),
        dir.path().join("zone_spec.json"),
    )
    .unwrap();
    let zeros = vec![0; 128];
    let records = serde_json::json!([{
        "dist_to_plane": 0.2,
        "hists": vec![zeros.clone(); 8],
        "reference_hist": zeros,
    }]);
    std::fs::write(dir.path().join("distance_data.json"), records.to_string()).unwrap();
    let out = tprf()
        .args(["calibrate", "tmf8820"])
        .arg(dir.path())
        .arg("-o")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("distance_data.json:1:")
            && err.contains("[0].hists")
            && err.contains("8 zones"),
        "{err}"
    );
}
