//! Capture format versions: a version-1 bundle recorded before version 2 existed
//! (`tests/fixtures/capture-v1/`, see `tests/fixtures/README.md`) still reads and verifies,
//! through the library and `tprf replay`, and the current writer's bundles say version 2 and
//! their kind.

use std::path::{Path, PathBuf};
use std::process::Command;
use tprf::capture::{CaptureData, CaptureKind, Manifest, read_capture};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/capture-v1")
}

#[test]
fn a_version_1_bundle_still_reads_with_its_recorded_numbers() {
    let capture = read_capture(&fixture()).unwrap();
    let Manifest::Scope(manifest) = &capture.manifest else {
        panic!("a version-1 bundle is a scope capture")
    };
    assert_eq!(manifest.format_version, 1);
    assert_eq!(manifest.kind, CaptureKind::Scope);
    assert_eq!(manifest.instrument.model, "DS1054Z");
    assert_eq!(manifest.settings.unwrap().timebase.seconds_per_div, 5e-9);
    let CaptureData::Scope(shots) = &capture.data else {
        panic!("scope data")
    };
    assert_eq!(shots.len(), 2);
    assert!(shots.iter().all(|s| s.waveform.len() == 60));
    // The first sample of shot 1 as the old binary wrote it in waveform-0001.csv.
    let csv = std::fs::read_to_string(fixture().join("waveform-0001.csv")).unwrap();
    let first = csv.lines().nth(1).unwrap();
    let (t, v) = first.split_once(',').unwrap();
    assert_eq!(shots[0].waveform.time_s(0), t.parse::<f64>().unwrap());
    assert_eq!(shots[0].waveform.volts[0], v.parse::<f32>().unwrap());
}

#[test]
fn replay_verifies_a_version_1_bundle_and_a_changed_byte_fails_it() {
    let out = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .arg("replay")
        .arg(fixture())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("2 of 2 requested, every checksum verified")
    );
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(fixture()).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dir.path().join(entry.file_name())).unwrap();
    }
    let bin = dir.path().join("waveform-0002.bin");
    let mut bytes = std::fs::read(&bin).unwrap();
    bytes[10] ^= 1;
    std::fs::write(&bin, bytes).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .arg("replay")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("waveform-0002.bin: SHA-256"));
}

#[test]
fn a_version_1_manifest_that_names_a_kind_or_a_version_2_one_without_is_refused() {
    let text = std::fs::read_to_string(fixture().join("capture.json")).unwrap();
    let path = Path::new("capture.json");
    let with_kind = text.replacen(
        "\"format_version\": 1,",
        "\"format_version\": 1,\n  \"kind\": \"scope\",",
        1,
    );
    let err = tprf::capture::parse_manifest(with_kind.as_bytes(), path).unwrap_err();
    assert!(err.to_string().contains("version 1 has no `kind`"), "{err}");
    let v2_without = text.replacen("\"format_version\": 1,", "\"format_version\": 2,", 1);
    let err = tprf::capture::parse_manifest(v2_without.as_bytes(), path).unwrap_err();
    assert!(err.to_string().contains("must say its `kind`"), "{err}");
    let v3 = text.replacen("\"format_version\": 1,", "\"format_version\": 3,", 1);
    let err = tprf::capture::parse_manifest(v3.as_bytes(), path).unwrap_err();
    assert!(err.to_string().contains("version 3 is not"), "{err}");
}
