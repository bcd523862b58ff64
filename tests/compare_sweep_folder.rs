//! `tprf compare --sweep FOLDER --scene S`: a folder of capture bundles compared as one sweep.
//! Two bundles of posed records of a plane (the sensor exactly where the arm says, the plane
//! where the scene puts it) are fitted as one sensor unit: their records' eyes and the emitter
//! that rides with them are placed at the poses, so the model explains the counts to their
//! Poisson noise. A folder with no bundles, and one holding a link, are refused by name.

mod synthetic_tmf8820;

use std::path::Path;
use tprf::compare::mounting::correction_matrix;

/// The scene and the fit's settings every run here takes.
fn arguments() -> Vec<std::ffi::OsString> {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/tmf8820-plane.json");
    let mut args: Vec<std::ffi::OsString> = vec!["--scene".into(), scene.into()];
    for a in [
        "--samples",
        "65536",
        "--unit-response",
        "reference",
        "--held-out",
        "none",
    ] {
        args.push(a.into());
    }
    args
}

fn compare(folder: &Path, out: &Path) -> std::process::Output {
    let args = arguments();
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    synthetic_tmf8820::run_compare_sweep(folder, out, &refs)
}

#[test]
fn a_folder_of_posed_captures_is_one_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("captures");
    std::fs::create_dir(&folder).unwrap();
    let exact = correction_matrix([0.0; 3], [0.0; 3]);
    let poses: Vec<_> = (0..12).map(synthetic_tmf8820::arm_pose).collect();
    synthetic_tmf8820::write_posed_capture(&folder.join("a"), &poses[..6], &exact, 0.0, 2_000);
    synthetic_tmf8820::write_posed_capture(&folder.join("b"), &poses[6..], &exact, 0.0, 3_000);
    // Not a bundle: ignored.
    std::fs::write(folder.join("README"), "two bundles").unwrap();
    let args = arguments();
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    let (report, stdout) =
        synthetic_tmf8820::compare_sweep(&folder, &dir.path().join("report"), &refs);
    let rows = report["sweep"]["rows"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        12 * 9,
        "every record of both bundles, every zone"
    );
    for bundle in ["a record", "b record"] {
        assert!(
            rows.iter().any(|r| r["record"]
                .as_str()
                .unwrap()
                .contains(&format!("/{bundle}"))),
            "{bundle} in the rows"
        );
    }
    let deviance = synthetic_tmf8820::headline(&report, "deviance per dof");
    // The model is the truth here (poses exact, emitter at the eye): the misfit is the counts'
    // noise and the renders', near 1. With the eye left at the template's place (no poses) or
    // the light left behind, the simulated returns would sit at other distances than the
    // measured ones.
    assert!(deviance < 1.5, "deviance per dof {deviance}\n{stdout}");
}

#[test]
fn a_folder_without_bundles_or_with_a_link_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = compare(&empty, &dir.path().join("r1"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("empty") && err.contains("no capture bundles"),
        "{err}"
    );
    let linked = dir.path().join("linked");
    std::fs::create_dir(&linked).unwrap();
    std::os::unix::fs::symlink("/etc", linked.join("elsewhere")).unwrap();
    let out = compare(&linked, &dir.path().join("r2"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("elsewhere") && err.contains("a link"), "{err}");
}
