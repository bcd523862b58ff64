//! The real `tprf` binary on real files: render to each format, check, and exit codes.

mod common;

use common::repo_path;
use std::process::Command;

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

#[test]
fn render_writes_csv_with_the_documented_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plane.csv");
    let status = tprf()
        .args([
            "render",
            repo_path("scenes/plane.json").to_str().unwrap(),
            "--samples",
            "20000",
            "--max-bounces",
            "2",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("t_start_s,t_end_s,total,bounce_0,bounce_1,bounce_2,beyond_2,total_std_error")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 220);
    // Bins are contiguous: each row starts where the previous one ended; 1 cm is 33.356 ps.
    for pair in rows.windows(2) {
        assert_eq!(pair[0][1], pair[1][0]);
    }
    assert!((rows[0][1] - rows[0][0] - 0.01 / 299_792_458.0).abs() < 1e-20);
    assert!((rows[0][0] - 1.9 / 299_792_458.0).abs() < 1e-20);
    // total = sum of the layers.
    for r in &rows {
        assert!((r[2] - (r[3] + r[4] + r[5] + r[6])).abs() <= 1e-12 * r[2].abs().max(1e-300));
    }
    let summary = String::from_utf8(status.stdout).unwrap();
    assert!(summary.contains("written"), "{summary}");
}

#[test]
fn render_writes_json_with_metadata_and_npy_with_image_shape() {
    let dir = tempfile::tempdir().unwrap();
    let json_path = dir.path().join("cb.json");
    let npy_path = dir.path().join("cb.npy");
    let scene = repo_path("scenes/cornell-box.json");
    for path in [&json_path, &npy_path] {
        let o = tprf()
            .args([
                "render",
                scene.to_str().unwrap(),
                "--samples",
                "4",
                "--seed",
                "7",
                "-o",
            ])
            .arg(path)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    assert_eq!(doc["seed"], 7);
    assert_eq!(doc["samples_per_pixel"], 4);
    assert_eq!(doc["method"], "path");
    assert_eq!(doc["scene"]["sha256"].as_str().unwrap().len(), 64);
    assert_eq!(doc["time_axis"]["count"], 300);
    assert_eq!(doc["pixels"]["width"], 32);
    assert_eq!(doc["total"].as_array().unwrap().len(), 1024);
    assert!(doc["layers"]["beyond_8"].is_array());
    assert!(doc["units"]["values"].as_str().unwrap().contains("sr^-1"));
    let bytes = std::fs::read(&npy_path).unwrap();
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(header.contains("'shape': (32, 32, 300)"), "{header}");
    assert_eq!(bytes.len() - 10 - header_len, 32 * 32 * 300 * 8);
    // The npy total equals the JSON total, pixel by pixel.
    let first_pixel = &doc["total"][0];
    let data = &bytes[10 + header_len..];
    for b in 0..300 {
        let v = f64::from_le_bytes(data[8 * b..8 * b + 8].try_into().unwrap());
        assert_eq!(v, first_pixel[b].as_f64().unwrap());
    }
}

#[test]
fn csv_output_is_the_same_for_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo_path("scenes/corner.json");
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("corner-{threads}.csv"));
        let o = tprf()
            .args([
                "render",
                scene.to_str().unwrap(),
                "--samples",
                "10000",
                "--threads",
                threads,
                "-o",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success());
        outputs.push(std::fs::read(&out).unwrap());
    }
    assert_eq!(outputs[0], outputs[1]);
}

#[test]
fn check_plans_the_cells_method_and_says_what_memory_leaves_out() {
    let corner = repo_path("scenes/corner.json");
    let plan = |extra: &[&str]| {
        let o = tprf()
            .args(["check", corner.to_str().unwrap(), "--method", "cells"])
            .args(["--cell-size", "0.25", "--eye-grid", "32"])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    // Two 2 m planes at 0.25 m: 8 x 8 cells each, graded toward the one line where they meet,
    // two sides per patch.
    let text = plan(&[]);
    for fragment in [
        "352 patch sides of at most 0.25 m; 0 patches culled",
        "primitive 0: 1 contact line(s), 88 patches where a uniform grid has 64",
        "primitive 1: 1 contact line(s)",
        "bounces 0-1 on up to 256 x 256 directions per pixel",
        "(1024 plain, split near other surfaces)",
        "gather     kept, bounces 3 and 4 from the patches' quarters",
    ] {
        assert!(text.contains(fragment), "missing `{fragment}` in:\n{text}");
    }
    // With 8 MiB the quarters' kernels no longer fit, with 1 MiB not even the patches'.
    assert!(plan(&["--memory-limit-mib", "8"]).contains("quarters left out"));
    assert!(plan(&["--memory-limit-mib", "1"]).contains("gather     left out"));
    // A mirror is refused with the method named.
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("mirror.json");
    let text = std::fs::read_to_string(&corner).unwrap().replace(
        r#"{ "type": "lambertian", "albedo": 0.8 }"#,
        r#"{ "type": "mirror", "reflectance": 0.8 }"#,
    );
    std::fs::write(&scene, text).unwrap();
    let o = tprf()
        .args(["check", scene.to_str().unwrap(), "--method", "cells"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("--method cells"), "{err}");
}

#[test]
fn check_prints_the_plan_in_seconds_and_metres() {
    let o = tprf()
        .args(["check", repo_path("scenes/plane.json").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    for fragment in [
        "220 of 3.335641e-11 s",
        "1.900000 m to 4.100000 m",
        "memory",
        "paths longer than 4.100000 m",
    ] {
        assert!(text.contains(fragment), "missing `{fragment}` in:\n{text}");
    }
    let o = tprf()
        .args([
            "check",
            "--json",
            repo_path("scenes/cornell-box.json").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["eye"]["pixels"], 1024);
    assert_eq!(doc["bins"]["count"], 300);
}

#[test]
fn bad_invocations_fail_with_a_message_not_a_panic() {
    let o = tprf()
        .args(["render", "does-not-exist.json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("does-not-exist.json: cannot read the scene file")
    );
    let o = tprf()
        .args([
            "render",
            repo_path("scenes/plane.json").to_str().unwrap(),
            "-o",
            "out.png",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("use a name ending in .csv, .json, .npy or .npz")
    );
    let o = tprf()
        .args([
            "render",
            repo_path("scenes/cornell-box.json").to_str().unwrap(),
            "--memory-limit-mib",
            "1",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("would need"));
}

#[test]
fn absurd_thread_counts_are_refused_by_the_parser() {
    for bad in ["0", "100000", "1e3", "many"] {
        let o = tprf()
            .args([
                "render",
                repo_path("scenes/plane.json").to_str().unwrap(),
                "--threads",
                bad,
            ])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "--threads {bad}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("--threads"),
            "--threads {bad}"
        );
    }
}

#[test]
fn a_render_that_misses_caustics_says_so_and_bad_outputs_fail_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_path("scenes/corner.json"))
        .unwrap()
        .replace(r#""white": { "type": "lambertian", "albedo": 0.8 }"#, r#""white": { "type": "lambertian", "albedo": 0.8 }, "steel": { "type": "mirror", "reflectance": 0.9 }"#)
        .replace(r#""edge_v": [0, 0, 2], "material": "white""#, r#""edge_v": [0, 0, 2], "material": "steel""#);
    assert!(text.contains("\"steel\"") && text.matches("steel").count() == 2);
    let scene = dir.path().join("mirror-corner.json");
    std::fs::write(&scene, text).unwrap();
    let o = tprf()
        .args([
            "render",
            scene.to_str().unwrap(),
            "--samples",
            "2000",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        doc["left_out"]["energy_bound"].is_null(),
        "a caustic-missing render cannot claim a zero bound"
    );
    assert!(
        doc["left_out"]["note"]
            .as_str()
            .unwrap()
            .contains("caustic")
    );
    assert!(
        doc["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n.as_str().unwrap().contains("caustic"))
    );
    // An output that cannot be created fails at once and leaves nothing behind.
    let bad = dir.path().join("no-such-folder").join("out.csv");
    let o = tprf()
        .args(["render", scene.to_str().unwrap(), "-o"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no-such-folder does not exist"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let good = dir.path().join("out.csv");
    let o = tprf()
        .args(["render", scene.to_str().unwrap(), "--samples", "100", "-o"])
        .arg(&good)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(good.exists());
    // No temporary file of the writer (a random name beside the output) is left.
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| tprf::files::is_temporary_name(name))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_reader_closing_stdout_early_is_not_an_error() {
    // `tprf check ... | head -0`: the pipe's read end is closed before anything is written, so
    // the write fails with a broken pipe that the binary must treat as the reader's choice.
    let mut child = tprf()
        .args(["check", repo_path("scenes/plane.json").to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("error"), "{stderr}");
}

#[test]
fn notes_about_a_method_are_printed_only_for_that_method() {
    let plane = repo_path("scenes/plane.json");
    let check = |extra: &[&str]| {
        let o = tprf()
            .arg("check")
            .arg(&plane)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let path_plan = check(&[]);
    assert!(!path_plan.contains("--method cells"), "{path_plan}");
    assert!(path_plan.contains("paths longer than"), "{path_plan}");
    let cells_plan = check(&["--method", "cells"]);
    assert!(
        cells_plan.contains("note       --method cells"),
        "{cells_plan}"
    );
    assert!(!cells_plan.contains("paths longer than"), "{cells_plan}");
    let o = tprf()
        .arg("render")
        .arg(&plane)
        .args(["--samples", "100"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!stderr.contains("--method cells"), "{stderr}");
}

#[test]
fn an_os_error_is_printed_once() {
    for args in [
        &[
            "sense",
            "no-such-result.json",
            "--sensor",
            "gated",
            "-o",
            "-",
        ][..],
        &["render", "no-such-scene.json"][..],
    ] {
        let o = tprf()
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(stderr.matches("(os error 2)").count(), 1, "{stderr}");
    }
}

#[test]
fn what_would_fail_after_the_render_is_refused_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let refused = |args: &[&std::ffi::OsStr]| {
        let started = std::time::Instant::now();
        let o = tprf()
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .arg("render")
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8(o.stderr).unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {stderr}");
        // The plan is printed just before the render starts: refused means before it.
        assert!(!stderr.contains("sha256"), "{args:?} started: {stderr}");
        assert!(started.elapsed().as_secs() < 30);
        stderr
    };
    let os = |s: &str| std::ffi::OsString::from(s);
    // The tmf8820 reads 9 zones: neither a one-pixel cone nor a 32x32 image will do.
    for scene in ["scenes/plane.json", "scenes/cornell-box.json"] {
        let e = refused(&[&os(scene), &os("--sensor"), &os("tmf8820")]);
        assert!(
            e.contains("tmf8820 reads 9 zones")
                && e.contains("3x3 `zone_grid`")
                && e.contains("scenes/tmf8820-plane.json"),
            "{e}"
        );
    }
    // A measurement or output folder that does not exist.
    let missing = dir.path().join("missing").join("m.csv");
    let e = refused(&[
        &os("scenes/plane.json"),
        &os("--sensor"),
        &os("gated"),
        &os("--measurement"),
        missing.as_os_str(),
    ]);
    assert!(
        e.contains("--measurement") && e.contains("does not exist"),
        "{e}"
    );
    let e = refused(&[&os("scenes/plane.json"), &os("-o"), missing.as_os_str()]);
    assert!(e.contains("(-o)") && e.contains("mkdir -p"), "{e}");
    // Outputs that cannot be written: a name that is a folder, a folder that is a file.
    let folder = dir.path().join("taken.csv");
    std::fs::create_dir(&folder).unwrap();
    let e = refused(&[&os("scenes/plane.json"), &os("-o"), folder.as_os_str()]);
    assert!(e.contains("is a folder"), "{e}");
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let e = refused(&[
        &os("scenes/plane.json"),
        &os("-o"),
        file.join("out.csv").as_os_str(),
    ]);
    assert!(e.contains("is not a folder"), "{e}");
    // Nothing was left behind by the checks.
    let mut left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    left.sort();
    assert_eq!(left, ["file", "taken.csv"]);
}

#[test]
fn an_absurd_render_says_how_long_it_would_take_and_asks_for_yes() {
    let o = tprf()
        .arg("render")
        .arg(repo_path("scenes/plane.json"))
        .args(["--samples", "1000000000000"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("1.000e12 paths")
            && stderr.contains("take about")
            && stderr.contains("paths/s")
            && stderr.contains("--yes"),
        "{stderr}"
    );
}
