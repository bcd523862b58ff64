//! A catalogue of malformed import sources in `tests/malformed_imports/` (written by
//! `tools/make_malformed_imports.py`), each a small valid source with exactly one defect. Every
//! one must be refused through the binary with exit code 1 and a message naming the file, where
//! in it (record and field, or line and field) and what is wrong; never a panic, never a bundle.
//!
//! The expected fragments were written from what a user should be told.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::Command;

/// (file, importer, fragments the message must contain besides the file's name).
#[rustfmt::skip]
const CASES: &[(&str, &str, &[&str])] = &[
    ("tmf-short-zone.json", "tmf8820-json", &["at `[1].hists[4]`", "record 1", "127 bins, expected 128"]),
    ("tmf-negative-distance.json", "tmf8820-json", &["at `[0].dist_to_plane`", "-0.1 is not a positive distance"]),
    ("tmf-scaled-pose.json", "tmf8820-json", &["at `[0].pose`", "not orthonormal"]),
    ("tmf-reference-missing.json", "tmf8820-json", &["at `[1]`", "missing reference_hist"]),
    ("tmf-string-count.json", "tmf8820-json", &["at `[0].hists[2][7]`", "invalid type: string \"12\""]),
    ("tmf-truncated.json", "tmf8820-json", &[":1:2000:", "not valid JSON", "EOF"]),
    ("tmf-empty-list.json", "tmf8820-json", &["no records"]),
    ("ams-no-frame.txt", "ams-text", &["no complete frame", "lines 2-2", "starts mid-frame"]),
    ("sigrok-csv-bad-value.csv", "sigrok-csv", &["line 7, field 1 (V)", "\"0.3x\" is not a finite number"]),
    ("sigrok-csv-no-rate.csv", "sigrok-csv", &["no sample rate"]),
    ("sigrok-csv-ragged.csv", "sigrok-csv", &["line 6", "2 columns, the first row has 1"]),
    ("sigrok-sr-not-zip.sr", "sigrok-sr", &["not a sigrok session (zip)"]),
    ("sigrok-sr-version-3.sr", "sigrok-sr", &["zip entry version", "\"3\"", "only session format 2"]),
    ("sigrok-sr-no-samplerate.sr", "sigrok-sr", &["zip entry metadata, [device 1] samplerate", "missing"]),
    ("sigrok-sr-odd-chunk.sr", "sigrok-sr", &["zip entry analog-1-1-1", "5 bytes", "float32"]),
    ("csv-backwards-time.csv", "csv", &["line 4, field 1 (time)", "does not come after", "line 3"]),
    ("csv-uneven.csv", "csv", &["line 3, field 1 (time)", "0.500 steps off the even grid"]),
    ("csv-nan.csv", "csv", &["line 2, field 2 (value)", "\"nan\" is not a finite number"]),
    ("csv-empty.csv", "csv", &["0 samples"]),
    ("csv-three-columns.csv", "csv", &["line 2", "3 columns"]),
];

fn malformed_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/malformed_imports")
}

#[test]
fn every_malformed_source_is_refused_with_a_located_error() {
    let work = tempfile::tempdir().unwrap();
    let mut wrong = Vec::new();
    for (i, (file, importer, fragments)) in CASES.iter().enumerate() {
        let bundle = work.path().join(format!("b{i}"));
        let out = Command::new(env!("CARGO_BIN_EXE_tprf"))
            .args(["import", importer])
            .arg(malformed_dir().join(file))
            .arg("-o")
            .arg(&bundle)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let missing: Vec<&&str> = fragments
            .iter()
            .chain(std::iter::once(file))
            .filter(|f| !stderr.contains(**f))
            .collect();
        if out.status.code() != Some(1)
            || !missing.is_empty()
            || stderr.contains("panicked")
            || bundle.join("capture.json").exists()
        {
            wrong.push(format!(
                "{file}: exit {:?}, missing {missing:?}, bundle written: {}\n  {stderr}",
                out.status.code(),
                bundle.join("capture.json").exists()
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn every_file_in_the_folder_is_a_case() {
    let on_disk: BTreeSet<String> = std::fs::read_dir(malformed_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let listed: BTreeSet<String> = CASES.iter().map(|c| c.0.to_string()).collect();
    assert_eq!(on_disk, listed);
}
