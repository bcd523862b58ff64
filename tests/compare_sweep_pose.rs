//! `tprf compare --sweep` fitting a sensor's mounting on a robot arm across a posed sweep whose
//! truth is known: a TMF8820 over a plane at 16 tilted, turned poses, rendered and sensed here
//! with the sensor mounted 6, -4 and 10 mrad and 3, -2 and 5 mm off the arm's reported pose and
//! the plane 4 mm above where the template puts it (the truth, hidden from the comparison),
//! written as a histogram capture whose records carry the arm's poses. The binary, given the
//! poses and the template, fits the mounting and the plane's height once across the sweep
//! alongside the sensor unit; every direction it says it can fit must come back within its
//! standard errors, and the directions it holds must be ones the unit's offsets and time scales
//! could absorb.

mod synthetic_tmf8820;

use std::path::{Path, PathBuf};
use tprf::compare::mounting::correction_matrix;

fn repo_path(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The hidden truth: mounting rotation (mrad) and offset (mm), the plane's height (mm).
const TRUE_ROTATION_MRAD: [f64; 3] = [6.0, -4.0, 10.0];
const TRUE_OFFSET_MM: [f64; 3] = [3.0, -2.0, 5.0];
const TRUE_PLANE_MM: f64 = 4.0;
const RECORDS: usize = 16;

fn synthetic_posed_sweep(dir: &Path) -> PathBuf {
    let bundle = dir.join("posed");
    let poses: Vec<_> = (0..RECORDS).map(synthetic_tmf8820::arm_pose).collect();
    let mounting = correction_matrix(TRUE_ROTATION_MRAD, TRUE_OFFSET_MM);
    synthetic_tmf8820::write_posed_capture(&bundle, &poses, &mounting, TRUE_PLANE_MM * 1e-3, 1_000);
    bundle
}

/// Solve the square system a x = b by Gaussian elimination with partial pivoting.
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap();
        a.swap(col, pivot);
        b.swap(col, pivot);
        assert!(a[col][col].abs() > 1e-12, "the directions span the space");
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            for k in col..n {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| a[i][k] * x[k]).sum();
        x[i] = (b[i] - s) / a[i][i];
    }
    x
}

#[test]
fn a_mounting_hidden_in_a_posed_sweep_comes_back_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = synthetic_posed_sweep(dir.path());
    let sweep = dir.path().join("sweep.json");
    std::fs::write(
        &sweep,
        serde_json::json!({
            "description": "a TMF8820 at 16 arm poses over a plane",
            "template": repo_path("scenes/tmf8820-plane.json"),
            "capture": bundle,
            "records": "all",
            "pose": "from-record",
            "lights_at_eye": [0],
            "fit_geometry": {
                "mounting": true,
                "scene": [{ "pointer": "/shapes/0/corner/2", "name": "plane height" }]
            }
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
        "none",
    ];
    let extra: Vec<&std::ffi::OsStr> = extra.iter().map(std::ffi::OsStr::new).collect();
    let (report, stdout) =
        synthetic_tmf8820::compare_sweep(&sweep, &dir.path().join("report"), &extra);
    let deviance = synthetic_tmf8820::headline(&report, "deviance per dof");
    let geometry = &report["sweep"]["geometry"];
    let globals = report["sweep"]["global"].as_array().unwrap();
    let names: Vec<String> = geometry["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    assert_eq!(names.len(), 7, "{geometry}");
    // Each parameter's row: its name, or its name with why it is not separable.
    let rows: Vec<&serde_json::Value> = names
        .iter()
        .map(|n| {
            globals
                .iter()
                .find(|g| g["name"].as_str().unwrap().starts_with(n.as_str()))
                .unwrap_or_else(|| panic!("{n} in {globals:?}"))
        })
        .collect();
    let fitted_values: Vec<f64> = rows.iter().map(|r| r["value"].as_f64().unwrap()).collect();
    let truth: Vec<f64> = TRUE_ROTATION_MRAD
        .iter()
        .chain(&TRUE_OFFSET_MM)
        .chain([&TRUE_PLANE_MM])
        .copied()
        .collect();
    let vectors = |key: &str| -> Vec<(Vec<f64>, f64, f64)> {
        geometry[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| {
                (
                    d["vector"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_f64().unwrap())
                        .collect(),
                    d["retained"].as_f64().unwrap(),
                    d["std_error"].as_f64().unwrap_or(f64::NAN),
                )
            })
            .collect()
    };
    let (fitted, held) = (vectors("fitted"), vectors("held"));
    let context = format!("{geometry}\nvalues {fitted_values:?}\ntruth {truth:?}\n{stdout}");
    // What README quotes from this test (`-- --nocapture` shows it).
    eprintln!(
        "posed sweep: {} of 7 directions fitted, deviance {deviance:.2} per dof",
        geometry["fitted"].as_array().map_or(0, Vec::len)
    );
    assert!(deviance < 1.5, "deviance per dof {deviance}\n{context}");
    assert_eq!(fitted.len() + held.len(), 7, "{context}");
    // Tilted, turned poses over a plane see the mounting from many sides: most directions are
    // fittable (a plane cannot fix where along itself the sensor is, so not necessarily all).
    assert!(fitted.len() >= 4, "{context}");
    // The error of the fitted values in the basis of the directions: along each fitted one it
    // is the fit's error, within 4 of its standard errors.
    let basis: Vec<&Vec<f64>> = fitted.iter().chain(&held).map(|d| &d.0).collect();
    let a: Vec<Vec<f64>> = (0..7)
        .map(|row| basis.iter().map(|v| v[row]).collect())
        .collect();
    let error: Vec<f64> = fitted_values
        .iter()
        .zip(&truth)
        .map(|(v, t)| v - t)
        .collect();
    let components = solve(a, error);
    for (i, (_, retained, se)) in fitted.iter().enumerate() {
        assert!(
            se.is_finite() && *se > 0.0,
            "direction {i}: se {se}\n{context}"
        );
        let z = components[i] / se;
        assert!(
            z.abs() < 4.0,
            "fitted direction {i} (retained {retained}): error {} (z {z:.2})\n{context}",
            components[i]
        );
    }
    // What is held is what the unit absorbs (below 1% of the effect's amplitude).
    for (v, retained, _) in &held {
        assert!(*retained < 1e-4, "held {v:?} retains {retained}\n{context}");
    }
    // A parameter no held direction moves is estimated on its own: it comes back within 4 of
    // its standard errors; the others say in their row that they are not separable.
    let mut separable = 0;
    for (q, row) in rows.iter().enumerate() {
        let alone = held.iter().all(|(v, _, _)| v[q].abs() < 0.01);
        let named = row["name"].as_str().unwrap();
        assert_eq!(
            alone,
            !named.contains("not separable"),
            "{named}\n{context}"
        );
        if alone {
            separable += 1;
            let se = row["std_error"].as_f64().unwrap();
            let z = (fitted_values[q] - truth[q]) / se;
            assert!(
                z.abs() < 4.0,
                "{named}: {} against {} (z {z:.2})\n{context}",
                fitted_values[q],
                truth[q]
            );
        }
    }
    assert!(separable >= 1, "{context}");
}
