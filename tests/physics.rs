//! The path tracer against closed forms: the co-located plane of docs/ground-truths.md, a small patch's
//! exact arrival time, and energy conservation in a closed sphere (the furnace test).
//!
//! Tolerances are statistical: each bin's error is divided by the standard error the renderer
//! itself estimates from its samples (a z score), and the spread of all z scores is checked with
//! a chi-square. Seeds are fixed, so the tests are deterministic; the limits are chosen so a
//! correct renderer would fail them with probability below about 1e-4 for any seed.

mod common;

use common::{load, parse, render_with, score, sum_z};
use std::f64::consts::PI;
use tprf::render::analytic;

#[test]
fn plane_matches_its_closed_form_in_every_bin() {
    let scene = load("scenes/plane.json");
    let tprf = render_with(&scene, scene.defaults.samples, 1, 4);
    let truth = analytic::plane_flat(&tprf.axis, 0.5, 1.0 / (4.0 * PI), 1.0, 60f64.to_radians());
    let s = score(&tprf.total, &tprf.total_variances(), &truth);
    // 220 bins: P(max |z| > 4.9) is about 2e-4 for a correct estimator.
    s.assert_consistent(4.9, "plane");
    // The window total is far more precise than any bin: it catches small systematic errors.
    let z = sum_z(&tprf, 0, truth.iter().sum());
    assert!(z.abs() < 4.5, "plane total is {z:.2} standard errors off");
    assert!(
        s.relative_l1 < 0.01,
        "relative L1 error {:.4} at the default sample count",
        s.relative_l1
    );
    // Single scattering only: every other layer is exactly empty.
    for layer in [0, 2, 3, 4, 5] {
        assert_eq!(tprf.layer_sum(layer), 0.0, "layer {layer}");
    }
}

#[test]
fn isotropic_eye_over_the_plane_matches_its_closed_form() {
    let text = std::fs::read_to_string(common::repo_path("scenes/plane.json"))
        .unwrap()
        .replace("\"response\": \"flat\"", "\"response\": \"isotropic\"");
    let scene = parse(&text);
    let tprf = render_with(&scene, 1 << 20, 2, 2);
    let truth =
        analytic::plane_isotropic(&tprf.axis, 0.5, 1.0 / (4.0 * PI), 1.0, 60f64.to_radians());
    score(&tprf.total, &tprf.total_variances(), &truth).assert_consistent(4.9, "isotropic plane");
    let z = sum_z(&tprf, 0, truth.iter().sum());
    assert!(
        z.abs() < 4.5,
        "isotropic plane total is {z:.2} standard errors off"
    );
}

/// A 1 mm patch lit from (-1, 0, 1) and seen from (1, 0, 1): its light arrives at exactly
/// d1 + d2 = 2 sqrt 2 m, and to first order in the patch size that does not vary over it.
#[test]
fn a_small_patch_arrives_in_exactly_the_right_bin() {
    let scene = parse(
        r#"{
        "materials": { "m": { "type": "lambertian", "albedo": 1.0 } },
        "shapes": [ { "type": "quad", "corner": [-0.0005, -0.0005, 0], "edge_u": [0.001, 0, 0], "edge_v": [0, 0.001, 0], "material": "m" } ],
        "lights": [ { "type": "point", "position": [-1, 0, 1], "intensity_j_per_sr": 1.0 } ],
        "eye": { "position": [1, 0, 1], "look_at": [0, 0, 0], "up": [0, 0, 1],
                 "field_of_view": { "type": "cone", "half_angle_deg": 0.05 }, "response": "isotropic",
                 "bins": { "start_m": 2.8, "width_m": 0.001, "count": 60 } }
    }"#,
    );
    let tprf = render_with(&scene, 400_000, 3, 2);
    let expected_bin = ((2.0 * 2f64.sqrt() - 2.8) / 0.001).floor() as usize;
    for (b, &v) in tprf.total.iter().enumerate() {
        if b != expected_bin {
            assert_eq!(
                v, 0.0,
                "energy in bin {b}, expected only bin {expected_bin}"
            );
        }
    }
    // Radiance rho I cos1 / (pi d1^2) times the patch's solid angle A cos2 / d2^2.
    let cos = 1.0 / 2f64.sqrt();
    let truth = (1.0 / PI) * cos / 2.0 * (1e-6 * cos / 2.0);
    let z = (tprf.total[expected_bin] - truth) / tprf.total_std_error(expected_bin);
    assert!(
        z.abs() < 4.0,
        "patch energy {} against {truth}: z = {z}",
        tprf.total[expected_bin]
    );
}

/// Light and isotropic eye at the centre of a closed Lambertian sphere: bounce k carries
/// 4 rho^k I / R^2, bounce 1 arrives at exactly 2R, and bounce 2 spreads over [2R, 4R] as the
/// chord-length distribution c / (2 R^2).
#[test]
fn energy_is_conserved_bounce_by_bounce_in_a_closed_sphere() {
    let (rho, r) = (0.5, 1.0);
    let scene = parse(
        r#"{
        "materials": { "m": { "type": "lambertian", "albedo": 0.5 } },
        "shapes": [ { "type": "sphere", "center": [0, 0, 0], "radius": 1.0, "material": "m" } ],
        "lights": [ { "type": "point", "position": [0, 0, 0], "intensity_j_per_sr": 1.0 } ],
        "eye": { "position": [0, 0, 0], "direction": [0, 0, 1], "up": [0, 1, 0],
                 "field_of_view": { "type": "cone", "half_angle_deg": 180 }, "response": "isotropic",
                 "bins": { "start_m": 0.005, "width_m": 0.05, "count": 300 } }
    }"#,
    );
    let tprf = render_with(&scene, 200_000, 4, 6);
    for k in 1..=5u32 {
        let layer = k as usize;
        let sum = tprf.layer_sum(layer);
        // Each sample adds to one bin of a layer, so the bins are negatively correlated and the
        // summed bin variances bound the variance of the sum from above: a conservative z.
        let var: f64 = tprf.layer_variance_sum(layer);
        let truth = analytic::sphere_bounce_total(rho, 1.0, r, k);
        if var == 0.0 {
            // Bounce 1 has no randomness here (every direction sees the same radiance): exact.
            assert!(
                (sum / truth - 1.0).abs() < 1e-12,
                "bounce {k}: {sum} against {truth} with zero variance"
            );
        } else {
            let z = (sum - truth) / var.sqrt();
            assert!(z.abs() < 4.5, "bounce {k}: {sum} against {truth}, z = {z}");
        }
    }
    // Bounce 1 in the single bin holding l = 2R.
    let first = tprf.axis.bin_of_path_m(2.0 * r).unwrap();
    let layer1 = tprf.pixel_layer(1, 0);
    assert!(
        layer1
            .iter()
            .enumerate()
            .all(|(b, &v)| (b == first) == (v != 0.0)),
        "bounce 1 must sit in bin {first} only"
    );
    // Bounce 2's shape against the chord distribution.
    let shares = analytic::sphere_second_bounce_shares(&tprf.axis, r);
    let total2 = analytic::sphere_bounce_total(rho, 1.0, r, 2);
    let truth2: Vec<f64> = shares.iter().map(|s| s * total2).collect();
    score(tprf.pixel_layer(2, 0), &tprf.layer_variances(2), &truth2)
        .assert_consistent(4.9, "sphere bounce 2");
}

/// A triangle mesh read from OBJ and from binary STL gives the plane's closed form too.
#[test]
fn mesh_planes_from_obj_and_stl_match_the_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "v -20 -20 0\nv 20 -20 0\nv 20 20 0\nv -20 20 0\nf 1 2 3\nf 1 3 4\n";
    std::fs::write(dir.path().join("plane.obj"), obj).unwrap();
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&2u32.to_le_bytes());
    for tri in [
        [
            [-20.0f32, -20.0, 0.0],
            [20.0, -20.0, 0.0],
            [20.0, 20.0, 0.0],
        ],
        [[-20.0, -20.0, 0.0], [20.0, 20.0, 0.0], [-20.0, 20.0, 0.0]],
    ] {
        stl.extend_from_slice(&[0u8; 12]);
        for v in tri {
            for x in v {
                stl.extend_from_slice(&x.to_le_bytes());
            }
        }
        stl.extend_from_slice(&[0, 0]);
    }
    std::fs::write(dir.path().join("plane.stl"), stl).unwrap();
    let base = std::fs::read_to_string(common::repo_path("scenes/plane.json")).unwrap();
    for mesh in ["plane.obj", "plane.stl"] {
        let text = base.replace(
            r#"{ "type": "quad", "corner": [-20, -20, 0], "edge_u": [40, 0, 0], "edge_v": [0, 40, 0], "material": "paper" }"#,
            &format!(r#"{{ "type": "mesh", "file": "{mesh}", "material": "paper" }}"#),
        );
        assert!(
            text.contains("\"mesh\""),
            "the plane scene's quad line changed; update this test"
        );
        let file = dir.path().join(format!("{mesh}.json"));
        std::fs::write(&file, text).unwrap();
        let scene = tprf::scene::load(&file).unwrap();
        assert_eq!(scene.primitives.len(), 2);
        let tprf = render_with(&scene, 1 << 19, 5, 2);
        let truth =
            analytic::plane_flat(&tprf.axis, 0.5, 1.0 / (4.0 * PI), 1.0, 60f64.to_radians());
        score(&tprf.total, &tprf.total_variances(), &truth).assert_consistent(4.9, mesh);
        let z = sum_z(&tprf, 0, truth.iter().sum());
        assert!(z.abs() < 4.5, "{mesh}: total is {z:.2} standard errors off");
    }
}

/// A laser pointing straight down at a plane, seen by a co-located flat eye: integrating the spot's
/// radiance gives H = rho Q / (pi h^2) (1 - cos^5 d) / (5 (1 - cos d)) for divergence d, all of it
/// arriving between 2h and 2h / cos d.
#[test]
fn a_laser_spot_matches_its_closed_form() {
    let scene = parse(
        r#"{
        "materials": { "m": { "type": "lambertian", "albedo": 0.8 } },
        "shapes": [ { "type": "quad", "corner": [-5, -5, 0], "edge_u": [10, 0, 0], "edge_v": [0, 10, 0], "material": "m" } ],
        "lights": [ { "type": "laser", "position": [0, 0, 2], "direction": [0, 0, -1], "divergence_deg": 5, "energy_j": 1.0 } ],
        "eye": { "position": [0, 0, 2], "direction": [0, 0, -1], "up": [0, 1, 0],
                 "field_of_view": { "type": "cone", "half_angle_deg": 30 }, "response": "flat",
                 "bins": { "start_m": 3.9, "width_m": 0.002, "count": 100 } }
    }"#,
    );
    let tprf = render_with(&scene, 1 << 20, 6, 2);
    let (rho, h, d) = (0.8f64, 2.0f64, 5f64.to_radians());
    let truth = rho / (PI * h * h) * (1.0 - d.cos().powi(5)) / (5.0 * (1.0 - d.cos()));
    let z = sum_z(&tprf, 0, truth);
    assert!(
        z.abs() < 4.5,
        "laser spot total {} against {truth}: z = {z:.2}",
        tprf.total_sum()
    );
    let (lo, hi) = (2.0 * h, 2.0 * h / d.cos());
    for (b, &v) in tprf.total.iter().enumerate() {
        let (a, e) = (tprf.axis.bin_start_m(b), tprf.axis.bin_start_m(b + 1));
        if e <= lo || a >= hi {
            assert_eq!(v, 0.0, "light outside [2h, 2h / cos d] in bin {b}");
        }
    }
}
