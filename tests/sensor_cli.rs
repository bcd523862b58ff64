//! `tprf sense` and `tprf render --sensor` run as a user would: files in, CSV and sidecar out,
//! and bad sensor input answered with a located message and exit code 1, not a panic.

use std::process::Command;

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

#[test]
fn render_then_sense_writes_a_measurement_with_its_settings() {
    let dir = tempfile::tempdir().unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/plane.json");
    let tprf_json = dir.path().join("plane.json");
    let m_csv = dir.path().join("m.csv");
    let status = tprf()
        .args(["render", scene.to_str().unwrap(), "--samples", "64", "-o"])
        .arg(&tprf_json)
        .args(["--sensor", "gated", "--measurement"])
        .arg(&m_csv)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let csv = std::fs::read_to_string(&m_csv).unwrap();
    assert!(
        csv.starts_with("pixel,channel,name,value_electrons,expected_electrons"),
        "{csv}"
    );
    assert_eq!(csv.lines().count(), 4);

    let cw_csv = dir.path().join("cw.csv");
    let out = tprf()
        .arg("sense")
        .arg(&tprf_json)
        .args(["--sensor", "cw-tof", "-o"])
        .arg(&cw_csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("cw.sensor.json")).unwrap())
            .unwrap();
    assert_eq!(side["units"]["value"], "electrons");
    assert_eq!(side["sensor_settings"]["readout"]["type"], "cw");
    let depth = side["cw_estimates"][0]["depth_m"].as_f64().unwrap();
    // The plane is 1 m below the eye; a 60-degree cone sees paths up to the window end (4.1 m).
    assert!(depth > 1.0 && depth < 2.05, "{depth}");
}

#[test]
fn a_bad_sensor_file_is_refused_with_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\n  \"description\": \"x\",\n  \"lihgt\": {}\n}\n").unwrap();
    let out = tprf()
        .args(["sense", "nothing.json", "--sensor"])
        .arg(&bad)
        .args(["-o", "x.csv"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.json:3:") && err.contains("lihgt"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
    /// No byte sequence makes the sensor-file parser or the TPRF reader panic.
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = tprf::sensor::preset::parse_sensor(std::path::Path::new("fuzz.json"), &text, None);
        let _ = tprf::output::parse_tprf_json(std::path::Path::new("fuzz.json"), &text);
    }

    /// Mutations of a real preset (one character replaced) give a sensor or an error, never a
    /// panic, and a sensor that loads also senses a small TPRF without panicking.
    #[test]
    fn mutated_presets_never_panic(pos in 0usize..4000, c in proptest::prelude::any::<char>()) {
        let base = tprf::sensor::preset::preset_text("gated").unwrap();
        let mut chars: Vec<char> = base.chars().collect();
        let i = pos % chars.len();
        chars[i] = c;
        let text: String = chars.into_iter().collect();
        if let Ok(loaded) = tprf::sensor::preset::parse_sensor(std::path::Path::new("m.json"), &text, None) {
            let grid = tprf::tprf::TimeAxis::from_seconds(1e-9, 1e-10, 8);
            let _ = loaded.sensor.sense_bins(&[&[1e-3; 8]], &grid, "pixel");
        }
    }
}

#[test]
fn the_measurement_names_its_first_column_after_the_eye() {
    // A zone eye (the TMF8820's 3x3 grid) writes `zone`; an image eye writes `pixel`.
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for (scene, sensor, first) in [
        (
            "scenes/tmf8820-plane.json",
            "tmf8820",
            "zone,channel,t_start_s,",
        ),
        ("scenes/cornell-box.json", "gated", "pixel,channel,name,"),
    ] {
        let m_csv = dir.path().join("m.csv");
        let o = tprf()
            .arg("render")
            .arg(root.join(scene))
            .args(["--samples", "16", "--sensor", sensor, "--measurement"])
            .arg(&m_csv)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let csv = std::fs::read_to_string(&m_csv).unwrap();
        assert!(
            csv.starts_with(first),
            "{scene}: {}",
            &csv[..80.min(csv.len())]
        );
    }
}
