//! The same command gives the same bytes with one worker thread and with two: every render
//! method's JSON and CSV output, and the sensor's noisy measurement and its sidecar, run through
//! the real binary.
//!
//! The JSON result records the render's wall time (`stats.wall_seconds`); that one value is
//! blanked before comparing, every other byte must match.

mod common;

use common::repo_path;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Run `tprf` with `args` and `--threads threads`, failing the test with its stderr if it fails.
fn run(args: &[&str], threads: &str) {
    let o = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .args(args)
        .args(["--threads", threads])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "tprf {args:?} --threads {threads} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The JSON result's text with the value of `"wall_seconds"` replaced by `0`.
fn without_wall_time(json: &str) -> String {
    let key = "\"wall_seconds\":";
    let start = json
        .find(key)
        .expect("the JSON result records its wall time")
        + key.len();
    let rest = &json[start..];
    let end = rest
        .find([',', '}', '\n'])
        .expect("the wall time is followed by more JSON");
    format!("{} 0{}", &json[..start], &rest[end..])
}

/// Render `scene` with `options` to `name.json` and `name.csv` under `dir` with 1 and 2 threads,
/// and assert both outputs are the same (the JSON but for its wall time).
fn assert_render_thread_independent(dir: &Path, scene: &Path, options: &[&str], name: &str) {
    let mut outputs: Vec<Vec<(String, Vec<u8>)>> = Vec::new();
    for threads in ["1", "2"] {
        let mut these = Vec::new();
        for ext in ["json", "csv"] {
            let out = dir.join(format!("{name}-{threads}.{ext}"));
            let mut args = vec!["render", scene.to_str().unwrap()];
            args.extend_from_slice(options);
            args.extend_from_slice(&["-o", out.to_str().unwrap()]);
            run(&args, threads);
            let bytes = std::fs::read(&out).unwrap();
            let bytes = if ext == "json" {
                without_wall_time(std::str::from_utf8(&bytes).unwrap()).into_bytes()
            } else {
                bytes
            };
            these.push((ext.to_string(), bytes));
        }
        outputs.push(these);
    }
    for ((ext, one), (_, two)) in outputs[0].iter().zip(&outputs[1]) {
        assert!(
            one == two,
            "{name}: the .{ext} output differs between --threads 1 and --threads 2"
        );
    }
}

/// The Cornell box with a 4 x 4 eye: area-lit, so bounce 2 goes through the links, and small
/// enough to render in about a second at coarse settings.
fn small_cornell_box(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo_path("scenes/cornell-box.json")).unwrap();
    let (full, small) = (
        "\"width\": 32, \"height\": 32",
        "\"width\": 4, \"height\": 4",
    );
    assert!(text.contains(full), "scenes/cornell-box.json's eye changed");
    let path = dir.join("cornell-box-4x4.json");
    std::fs::write(&path, text.replace(full, small)).unwrap();
    path
}

#[test]
fn path_tracer_output_is_the_same_for_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let corner = repo_path("scenes/corner.json");
    let options = ["--method", "path", "--samples", "20000"];
    assert_render_thread_independent(dir.path(), &corner, &options, "path-corner");
}

#[test]
fn cells_output_is_the_same_for_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let options = ["--method", "cells", "--cell-size", "0.5", "--eye-grid", "4"];
    let cornell = small_cornell_box(dir.path());
    assert_render_thread_independent(dir.path(), &cornell, &options, "cells-cornell");
    let corner = repo_path("scenes/corner.json");
    let options = [
        "--method",
        "cells",
        "--cell-size",
        "0.25",
        "--eye-grid",
        "16",
    ];
    assert_render_thread_independent(dir.path(), &corner, &options, "cells-corner");
}

#[test]
fn sensor_noise_is_the_same_for_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo_path("scenes/tmf8820-plane.json");
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let measurement = dir.path().join(format!("measurement-{threads}.csv"));
        let result = dir.path().join(format!("result-{threads}.csv"));
        run(
            &[
                "render",
                scene.to_str().unwrap(),
                "--samples",
                "4000",
                "--sensor",
                "tmf8820",
                "--measurement",
                measurement.to_str().unwrap(),
                "-o",
                result.to_str().unwrap(),
            ],
            threads,
        );
        let sidecar = measurement.with_extension("sensor.json");
        outputs.push([
            std::fs::read(&measurement).unwrap(),
            std::fs::read(&sidecar).unwrap(),
            std::fs::read(&result).unwrap(),
        ]);
    }
    for (what, (one, two)) in ["measurement CSV", "measurement sidecar", "render CSV"]
        .iter()
        .zip(outputs[0].iter().zip(&outputs[1]))
    {
        assert!(one == two, "the {what} differs between --threads 1 and 2");
    }
}

#[test]
fn blanking_the_wall_time_leaves_every_other_byte() {
    let a = "{\"stats\": {\"rays\": 3, \"wall_seconds\": 1.25}, \"x\": 1}";
    let b = "{\"stats\": {\"rays\": 3, \"wall_seconds\": 7.5}, \"x\": 1}";
    let c = "{\"stats\": {\"rays\": 4, \"wall_seconds\": 7.5}, \"x\": 1}";
    assert_eq!(without_wall_time(a), without_wall_time(b));
    assert_ne!(without_wall_time(a), without_wall_time(c));
    assert_eq!(
        without_wall_time(a),
        "{\"stats\": {\"rays\": 3, \"wall_seconds\": 0}, \"x\": 1}"
    );
}
