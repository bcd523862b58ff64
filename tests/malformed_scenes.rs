//! A catalogue of malformed scene files in `tests/malformed/`, each a near-copy of
//! `scenes/plane.json` (or `scenes/corner.json`) with exactly one defect, named after it. Every
//! one must be refused with its own specific, located error: the file name, the JSON path of the
//! defect, its line, and words that tell the user what was expected; never a panic.
//!
//! The expectations were written from what a user should be told, before running the loader.

use std::collections::BTreeSet;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::Command;

/// (file in tests/malformed/, JSON path of the defect, 1-based line of the defect, fragments the
/// message must contain). A `None` path means the error is not about one value (invalid JSON, a
/// memory estimate); a `None` line means the defect has no line of its own.
type Case = (
    &'static str,
    Option<&'static str>,
    Option<usize>,
    &'static [&'static str],
);

#[rustfmt::skip]
const CASES: &[Case] = &[
    // --- Not JSON at all ---
    ("trailing-comma.json", None, Some(4), &["not valid JSON", "trailing comma"]),
    ("truncated.json", None, Some(13), &["not valid JSON", "EOF while parsing"]),
    ("number-too-large.json", None, Some(13), &["number out of range"]),
    // --- Structure: unknown or missing fields and tags ---
    ("unknown-top-level-field.json", Some("camera"), Some(3), &["unknown field `camera`", "expected one of", "`materials`", "`eye`"]),
    ("missing-eye.json", Some("(document root)"), None, &["missing field `eye`"]),
    ("unknown-material-type.json", Some("materials.paper.type"), Some(4), &["unknown variant `lambertain`", "`lambertian`", "`mirror`"]),
    ("unknown-response.json", Some("eye.response"), Some(17), &["unknown variant `flatt`", "`flat`", "`isotropic`", "`radiance`"]),
    // --- Values of the wrong type or shape ---
    ("vector-two-components.json", Some("eye.position"), Some(13), &["invalid length 2", "array of length 3"]),
    ("string-for-number.json", Some("eye.bins.width_m"), Some(18), &["invalid type: string \"0.01\"", "expected f64"]),
    // --- Shapes ---
    ("undefined-material.json", Some("shapes[1].material"), Some(8), &["unknown material `whit`", "the scene defines: white"]),
    ("degenerate-quad-parallel-edges.json", Some("shapes[0]"), Some(7), &["degenerate quad", "no area"]),
    ("degenerate-triangle-repeated-vertex.json", Some("shapes[1]"), Some(8), &["degenerate triangle", "no area"]),
    ("sphere-non-uniform-scale.json", Some("shapes[1].transform"), Some(8), &["sphere", "uniform scale", "ellipsoid"]),
    ("rotation-axis-zero.json", Some("shapes[0].transform[0]"), Some(7), &["rotation axis has zero length"]),
    ("scale-zero.json", Some("shapes[0].transform[1]"), Some(7), &["scale has a zero component"]),
    ("mesh-missing-file.json", Some("shapes[1].file"), Some(8), &["mesh `", "no-such-mesh.obj`", "cannot read the file"]),
    // The mesh entry names the scene file itself: it exists, but is neither OBJ nor STL.
    ("mesh-wrong-extension.json", Some("shapes[1].file"), Some(8), &["mesh-wrong-extension.json`", "unknown mesh format", ".obj or .stl"]),
    // --- Lights ---
    ("point-light-energy-and-intensity.json", Some("lights[0]"), Some(10), &["exactly one of `energy_j`", "`intensity_j_per_sr`"]),
    ("point-light-neither-energy-nor-intensity.json", Some("lights[0]"), Some(10), &["exactly one of `energy_j`", "`intensity_j_per_sr`"]),
    ("area-light-sphere.json", Some("lights[0].shape"), Some(10), &["area light", "`quad` or a `rectangle`"]),
    ("laser-divergence-above-90.json", Some("lights[0].divergence_deg"), Some(10), &["at most 90 degrees", "got 120"]),
    // --- Time bins ---
    ("bins-width-zero.json", Some("eye.bins.width_m"), Some(18), &["expected a positive number", "got 0"]),
    ("bins-width-negative.json", Some("eye.bins.width_m"), Some(18), &["expected a positive number", "got -0.01"]),
    ("bins-count-zero.json", Some("eye.bins.count"), Some(18), &["count of at least 1", "got 0"]),
    ("bins-mixed-units.json", Some("eye.bins"), Some(18), &["same unit", "`start_s` with `width_s`", "`start_m` with `width_m`"]),
    ("bins-missing-width.json", Some("eye.bins"), Some(18), &["missing the bin width", "`width_s`", "`width_m`"]),
    ("bins-start-twice.json", Some("eye.bins"), Some(18), &["start once", "`start_s` or `start_m`"]),
    // --- The eye ---
    ("eye-look-at-and-direction.json", Some("eye"), Some(12), &["exactly one of `look_at`", "`direction`"]),
    ("eye-up-parallel-to-direction.json", Some("eye.up"), Some(15), &["`up`", "parallel to the look direction"]),
    ("eye-look-at-equals-position.json", Some("eye.look_at"), Some(14), &["equals the eye position", "no look direction"]),
    ("eye-pose-and-position.json", Some("eye.position"), Some(13), &["`pose` or its `position`", "not both"]),
    ("eye-pose-with-up.json", Some("eye.up"), Some(14), &["`up` cannot be given with `pose`"]),
    ("eye-pose-scaled.json", Some("eye.pose"), Some(13), &["not orthonormal", "x column has length 2", "rotation and a translation only"]),
    ("eye-unplaced.json", Some("eye"), Some(12), &["place the eye", "`position`", "`pose`"]),
    ("cone-half-angle-zero.json", Some("eye.field_of_view.half_angle_deg"), Some(16), &["half-angle in (0, 180]", "got 0"]),
    ("cone-half-angle-120-flat.json", Some("eye.field_of_view.half_angle_deg"), Some(16), &["flat", "at most 90 degrees", "got 120"]),
    ("zones-empty.json", Some("eye.field_of_view.zones"), Some(16), &["field of view is empty", "at least one zone"]),
    ("zone-inverted-x-range.json", Some("eye.field_of_view.zones[0].x_deg"), Some(16), &["low < high", "got [10, -10]", "inverted"]),
    ("zones-not-multiple-of-columns.json", Some("eye.field_of_view.columns"), Some(16), &["3 zones", "rows of 2 columns"]),
    // 100000 bins x 4e6 pixels x (4 + 3) arrays (6 layers and the total) x (8 B value + 4 B
    // standard error) = 3.36e13 B = 30.6 TiB.
    ("image-exceeds-memory-limit.json", None, None, &["would need 30.6 TiB", "100000 bins x 4000000 pixels x 6 layers", "limit of 4.0 GiB"]),
    // --- Render defaults ---
    ("render-samples-zero.json", Some("render.samples"), Some(20), &["at least 1 sample"]),
    ("shape-overflows-after-transform.json", Some("shapes[1]"), Some(8), &["overflow to infinity after its transform"]),

    // --- Errors inside internally tagged objects (serde reads those whole before their fields):
    // the loader must still name the field and its line, not the object or the token after it.
    ("misspelt-material-field.json", Some("materials.paper.albdeo"), Some(4), &["unknown field `albdeo`", "expected `albedo`"]),
    ("albedo-above-one.json", Some("materials.paper.albedo"), Some(4), &["fraction in [0, 1]", "got 1.5"]),
    ("albedo-negative.json", Some("materials.paper.albedo"), Some(4), &["fraction in [0, 1]", "got -0.2"]),
    ("reflectance-above-one.json", Some("materials.steel.reflectance"), Some(5), &["fraction in [0, 1]", "got 1.01"]),
    ("missing-shape-material.json", Some("shapes[0]"), Some(7), &["missing field `material`"]),
    ("sphere-zero-radius.json", Some("shapes[1].radius"), Some(8), &["expected a positive number", "got 0"]),
    // The light is written over lines 10-15; the zero is on line 14.
    ("emission-gaussian-fwhm-zero.json", Some("lights[0].emission.fwhm_s"), Some(14), &["expected a positive number", "got 0"]),
    // `eye.field_of_view` alone would not say whether the width or the height is 0.
    ("image-width-zero.json", Some("eye.field_of_view.width"), Some(16), &["count of at least 1", "got 0"]),
    // Two materials named `paper`: the second must not silently replace the first.
    ("duplicate-material-name.json", Some("materials.paper"), Some(5), &["duplicate", "`paper`"]),
    // 1e10 x 1e10 pixels: must be refused by the memory check before anything is allocated
    // (once a multiply overflow panic).
    ("image-pixel-count-overflows.json", None, None, &["more than the limit of 4.0 GiB"]),
    // max_bounces = u64::MAX (once an add overflow panic in the memory check).
    ("max-bounces-overflows.json", Some("render.max_bounces"), Some(20), &["at most 1000 bounce layers", "got 18446744073709551615"]),
];

/// Cases whose file the test writes instead of committing it: bytes that are not UTF-8.
const GENERATED: &[Case] = &[("not-utf8.json", None, Some(2), &["not UTF-8"])];

fn malformed_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("malformed")
}

/// plane.json with two bytes that never occur in UTF-8 at the start of its description (line 2).
fn write_generated(dir: &Path) -> Vec<(PathBuf, &'static Case)> {
    let plane = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join("plane.json");
    let text = std::fs::read_to_string(plane).unwrap();
    let at = text
        .find("\"description\": \"")
        .expect("plane.json has a description")
        + 16;
    assert_eq!(
        text[..at].matches('\n').count(),
        1,
        "plane.json's description is on line 2"
    );
    let mut bytes = text.as_bytes()[..at].to_vec();
    bytes.extend_from_slice(b"\xff\xfe ");
    bytes.extend_from_slice(&text.as_bytes()[at..]);
    let path = dir.join(GENERATED[0].0);
    std::fs::write(&path, bytes).unwrap();
    vec![(path, &GENERATED[0])]
}

fn committed(cases: &'static [Case]) -> Vec<(PathBuf, &'static Case)> {
    cases
        .iter()
        .map(|c| (malformed_dir().join(c.0), c))
        .collect()
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> &str {
    payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("(no message)")
}

/// Load `file` in this process and compare the error with the case; `Err` says what is wrong.
fn check_case(file: &Path, &(name, path, line, fragments): &Case) -> Result<(), String> {
    let err = match catch_unwind(AssertUnwindSafe(|| tprf::scene::load(file))) {
        Err(payload) => {
            return Err(format!(
                "{name}: the loader panicked: {}",
                panic_message(&*payload)
            ));
        }
        Ok(Ok(_)) => return Err(format!("{name}: loaded without error")),
        Ok(Err(e)) => e.to_string(),
    };
    let shown = file.display().to_string();
    let mut problems = Vec::new();
    if !err.starts_with(&shown) || !err.contains(name) {
        problems.push(format!("does not start with the file name {shown}"));
    }
    if let Some(line) = line {
        let prefix = format!("{shown}:{line}:");
        if !err.starts_with(&prefix) {
            problems.push(format!("is not located at line {line} (`{prefix}`)"));
        }
    }
    if let Some(path) = path {
        let at = format!("at `{path}`: ");
        if !err.contains(&at) {
            problems.push(format!("does not name the JSON path (`{at}`)"));
        }
    }
    for fragment in fragments {
        if !err.contains(fragment) {
            problems.push(format!("does not say `{fragment}`"));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{name}: the error\n    {err}\n  {}",
            problems.join("\n  ")
        ))
    }
}

fn check_all(cases: &[(PathBuf, &'static Case)]) {
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|(file, case)| check_case(file, case).err())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} malformed scenes got the wrong error:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// Run `tprf check FILE`; `Err` says what is wrong unless it exits 1 with an `error:` naming the
/// file (exit code 101 would be a panic).
fn check_binary(file: &Path, name: &str) -> Result<(), String> {
    let out = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .arg("check")
        .arg(file)
        .output()
        .map_err(|e| format!("{name}: cannot run tprf: {e}"))?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    let mut problems = Vec::new();
    match out.status.code() {
        Some(1) => {}
        Some(101) => problems.push("exit code 101: tprf panicked".to_string()),
        Some(c) => problems.push(format!("exit code {c}, expected 1")),
        None => problems.push(format!("killed by a signal ({})", out.status)),
    }
    if !stderr.starts_with("error: ") {
        problems.push("stderr does not start with `error: `".to_string());
    }
    if !stderr.contains(name) {
        problems.push("stderr does not name the file".to_string());
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{name}: {}\n    stderr: {}",
            problems.join("; "),
            stderr.trim_end()
        ))
    }
}

fn check_all_binary(files: &[(PathBuf, &'static Case)]) {
    let failures: Vec<String> = files
        .iter()
        .filter_map(|(file, case)| check_binary(file, case.0).err())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} malformed scenes mishandled by `tprf check`:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}

#[test]
fn every_malformed_scene_gives_its_own_located_error() {
    check_all(&committed(CASES));
}

#[test]
fn a_scene_that_is_not_utf8_is_refused_at_the_bad_byte() {
    let dir = tempfile::tempdir().unwrap();
    check_all(&write_generated(dir.path()));
}

#[test]
fn tprf_check_exits_with_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = committed(CASES);
    files.extend(write_generated(dir.path()));
    check_all_binary(&files);
}

#[test]
fn the_catalogue_lists_every_file_once() {
    let on_disk: BTreeSet<String> = std::fs::read_dir(malformed_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    let mut listed = BTreeSet::new();
    for (name, ..) in CASES {
        assert!(listed.insert(name.to_string()), "{name} is listed twice");
    }
    assert!(
        on_disk.len() >= 24,
        "only {} malformed scenes in tests/malformed/",
        on_disk.len()
    );
    let unlisted: Vec<_> = on_disk.difference(&listed).collect();
    let missing: Vec<_> = listed.difference(&on_disk).collect();
    assert!(
        unlisted.is_empty(),
        "files in tests/malformed/ that no case checks: {unlisted:?}"
    );
    assert!(
        missing.is_empty(),
        "cases whose file is not in tests/malformed/: {missing:?}"
    );
    for (name, ..) in GENERATED {
        assert!(
            !on_disk.contains(*name),
            "{name} is written by the test and must not be committed"
        );
    }
}
