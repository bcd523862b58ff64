//! The deterministic cells solver (the seed's procedure) against closed forms, against the path
//! tracer, and its bound on the bounces of the discretised transfer it did not compute.
//!
//! The cells method has no statistical error; its error is discretisation (eye grid, patch
//! size), so its tolerances are stated discretisation limits measured for the settings used,
//! while comparisons with the path tracer take their z scores from the path tracer's variance.

mod common;

use common::{load, parse, render_with, repo_path};
use std::f64::consts::PI;
use tprf::render::{Method, RenderError, RenderSettings, analytic, render};
use tprf::scene::Scene;
use tprf::tprf::Tprf;

fn cells(scene: &Scene, cell_size_m: f64, eye_grid: usize, tolerance: f64) -> Tprf {
    let settings = RenderSettings {
        cell_size_m,
        eye_grid,
        tolerance,
        max_bounces: 8,
        ..Default::default()
    };
    render(scene, Method::Cells, &settings, &|_| {})
        .expect("cells render")
        .0
}

#[test]
fn cells_on_the_plane_converge_to_the_closed_form_at_second_order() {
    let scene = load("scenes/plane.json");
    let truth = analytic::plane_flat(
        &scene.eye.axis,
        0.5,
        1.0 / (4.0 * PI),
        1.0,
        60f64.to_radians(),
    );
    let l1 = |t: &Tprf| -> f64 {
        t.total
            .iter()
            .zip(&truth)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>()
            / truth.iter().sum::<f64>()
    };
    let coarse = cells(&scene, 1.0, 64, 1e-6);
    let fine = cells(&scene, 1.0, 128, 1e-6);
    // The window total is exact up to the eye grid's quadrature (measured 1e-5 at 64).
    let total_error = coarse.total_sum() / truth.iter().sum::<f64>() - 1.0;
    assert!(
        total_error.abs() < 1e-4,
        "window total off by {total_error:e}"
    );
    // Doubling the eye grid cuts the per-bin error about four times (measured 0.71% -> 0.17%).
    let (e64, e128) = (l1(&coarse), l1(&fine));
    assert!(
        e128 < 0.3 * e64,
        "L1 {e64} at 64 and {e128} at 128: not second order"
    );
    assert!(e128 < 0.0025, "L1 {e128} at an eye grid of 128");
    // Light arrives nowhere outside [2h, 2h / cos 60] = [2, 4] m.
    for (b, (&v, &t)) in coarse.total.iter().zip(&truth).enumerate() {
        assert!(v >= 0.0 && v.is_finite(), "bin {b}: {v}");
        if t == 0.0 {
            assert_eq!(
                v, 0.0,
                "energy in bin {b}, outside the closed form's support"
            );
        }
    }
}

#[test]
fn cells_and_path_tracer_agree_on_the_corner() {
    let scene = load("scenes/corner.json");
    let det = cells(&scene, 0.125, 64, 1e-6);
    let mc = render_with(&scene, 1 << 21, 11, 8);
    // Bounce 1 is computed at each eye sample exactly up to the eye grid (0.03% in its sum):
    // it must agree within the path tracer's own error.
    let sum = |t: &Tprf, k: usize| t.layer_sum(k);
    let var1: f64 = mc.layer_variance_sum(1);
    let z1 = (sum(&det, 1) - sum(&mc, 1)) / var1.sqrt();
    assert!(
        z1.abs() < 4.5,
        "bounce 1: cells {} path {} (z = {z1:.2})",
        sum(&det, 1),
        sum(&mc, 1)
    );
    // Bounces 2-4 carry the discretisation error of the patches. The solver's own estimate of
    // it is the change from the next coarser solve (0.25 m, eye grid 32): the error falls about
    // 2-4 times per halving (measured against the 2^31-sample reference below: bounce 3's sum
    // -0.37% at 0.25 m, -0.10% at 0.125 m; bounce 4's -2.2% and -1.1%), so the change bounds the
    // finer solve's error. Agreement means: within that estimate plus 4.5 path-tracer sigma.
    let coarse = cells(&scene, 0.25, 32, 1e-6);
    for k in 2..=4 {
        let var: f64 = mc.layer_variance_sum(k);
        let estimate = (sum(&det, k) - sum(&coarse, k)).abs();
        let diff = (sum(&det, k) - sum(&mc, k)).abs();
        assert!(
            diff < estimate + 4.5 * var.sqrt(),
            "bounce {k}: cells {} (estimated error {estimate:e}) path {} (sigma {:e})",
            sum(&det, k),
            sum(&mc, k),
            var.sqrt()
        );
        // The estimate must be informative, not a blanket (measured 0.02%, 0.27% and 1.1% of
        // bounces 2, 3 and 4).
        assert!(
            estimate < 0.05 * sum(&det, k),
            "bounce {k}: estimate {estimate:e}"
        );
    }
    // Against the converged reference (2^31 path samples, docs/convergence/corner-reference.json,
    // whose own expected relative L1 error is 1.7e-4): the issue's 0.1% relative L1 over every
    // bin, at the benchmark's 0.25 m / eye grid 32 (measured 8.2e-4) and at 0.125 m / 64
    // (measured 5.3e-4).
    let text =
        std::fs::read_to_string(repo_path("docs/convergence/corner-reference.json")).unwrap();
    let reference =
        tprf::report::Reference::from_json(&text, "corner-reference.json", &scene).unwrap();
    for (run, effort) in [
        (&cells(&scene, 0.25, 32, 1e-6), "0.25 m / 32"),
        (&det, "0.125 m / 64"),
    ] {
        let figures = tprf::report::measure(run, &reference);
        assert!(
            figures.rel_l1 < 1e-3,
            "relative L1 against the reference at {effort}: {:e}",
            figures.rel_l1
        );
    }
    // The whole window: within 0.5% (measured 0.05%) plus noise.
    let z = (det.total_sum() - mc.total_sum()) / mc.total_sum_variance().sqrt();
    let rel = det.total_sum() / mc.total_sum() - 1.0;
    assert!(
        rel.abs() < 0.005 || z.abs() < 4.5,
        "window total: {rel:e} relative, z = {z:.2}"
    );
}

#[test]
fn the_bound_covers_what_an_early_stop_leaves_out() {
    let scene = load("scenes/corner.json");
    let early = cells(&scene, 0.25, 16, 0.05);
    let late = cells(&scene, 0.25, 16, 1e-12);
    let bound = early
        .left_out
        .energy_bound
        .expect("the corner's transfer contracts, so a bound exists");
    let missing = late.total_sum() - early.total_sum();
    assert!(
        missing >= 0.0,
        "stopping early cannot add energy ({missing:e})"
    );
    assert!(
        missing <= bound,
        "left out {missing:e}, more than the bound {bound:e}"
    );
    assert!(
        bound <= 0.05 * early.total_sum() * 1.0001,
        "the bound must meet the requested tolerance"
    );
    assert!(late.left_out.energy_bound.unwrap() <= 1e-12 * late.total_sum() * 1.0001);
}

/// The corner with its window moved to 3-6 m of optical path: most of the light (bounces 1 and 2
/// within 3 m) arrives in the lead bins before the window, which the result drops.
fn corner_seen_from_3_m() -> Scene {
    let text = std::fs::read_to_string(repo_path("scenes/corner.json")).unwrap();
    let from_0 = r#""bins": { "start_m": 0.0, "width_m": 0.01, "count": 600 }"#;
    assert!(text.contains(from_0), "scenes/corner.json's bins changed");
    parse(&text.replace(
        from_0,
        r#""bins": { "start_m": 3.0, "width_m": 0.01, "count": 300 }"#,
    ))
}

#[test]
fn the_tolerance_holds_for_a_window_that_starts_late() {
    // The stop rule and the bound are about the window asked for, not the grid's lead bins:
    // measured against the light from before the window, --tol 0.01 once stopped 1.05% short.
    let scene = corner_seen_from_3_m();
    let reference = cells(&scene, 0.25, 16, 1e-12);
    let full = reference.total_sum();
    assert!(full > 0.0);
    for tolerance in [0.05, 0.01, 0.003] {
        let early = cells(&scene, 0.25, 16, tolerance);
        let shortfall = full - early.total_sum();
        assert!(
            shortfall >= 0.0,
            "--tol {tolerance}: stopping early cannot add energy ({shortfall:e})"
        );
        assert!(
            shortfall <= tolerance * full,
            "--tol {tolerance}: {:.3}% of the window's total left out",
            100.0 * shortfall / full
        );
        let bound = early.left_out.energy_bound.expect("the corner contracts");
        assert!(
            shortfall <= bound,
            "--tol {tolerance}: left out {shortfall:e}, more than the bound {bound:e}"
        );
        assert!(
            bound <= tolerance * early.total_sum() * 1.0001,
            "--tol {tolerance}: the bound {bound:e} is not within the tolerance of the window's \
             total {:e}",
            early.total_sum()
        );
    }
}

#[test]
fn cells_conserve_energy_and_stay_finite_in_a_closed_white_box() {
    // Six inward-facing walls of albedo 0.9 around a point light, seen by a full-sphere eye.
    let scene = parse(
        r#"{
        "materials": { "w": { "type": "lambertian", "albedo": 0.9 } },
        "shapes": [ { "type": "cube", "material": "w" } ],
        "lights": [ { "type": "point", "position": [0.1, -0.2, 0.05], "intensity_j_per_sr": 1.0 } ],
        "eye": { "position": [0, 0, 0], "direction": [0, 0, 1], "up": [0, 1, 0],
                 "field_of_view": { "type": "cone", "half_angle_deg": 180 }, "response": "isotropic",
                 "bins": { "start_m": 0.0, "width_m": 0.05, "count": 2000 } }
    }"#,
    );
    let t = cells(&scene, 0.5, 32, 1e-6);
    assert!(
        t.total
            .iter()
            .chain(t.layers.iter().flatten())
            .all(|v| v.is_finite() && *v >= 0.0)
    );
    // Each bounce can only lose energy (albedo 0.9, closed box): successive layers shrink by at
    // least that factor, allowing the uneven first bounce a little slack.
    for k in 2..=6 {
        let (prev, this) = (t.layer_sum(k - 1), t.layer_sum(k));
        assert!(
            this <= prev * 0.9 * 1.3,
            "bounce {k} ({this:e}) is not below bounce {} ({prev:e})",
            k - 1
        );
    }
    let mc = render_with(&scene, 1 << 18, 3, 8);
    let z = (t.layer_sum(1) - mc.layer_sum(1)) / mc.layer_variance_sum(1).sqrt();
    assert!(
        z.abs() < 4.5,
        "bounce 1 in the box: cells {} path {} (z = {z:.2})",
        t.layer_sum(1),
        mc.layer_sum(1)
    );
}

#[test]
fn the_cells_method_says_what_it_cannot_solve() {
    let text = std::fs::read_to_string(repo_path("scenes/corner.json"))
        .unwrap()
        .replace(
            r#""white": { "type": "lambertian", "albedo": 0.8 }"#,
            r#""white": { "type": "mirror", "reflectance": 0.8 }"#,
        );
    assert!(text.contains("mirror"));
    let scene = parse(&text);
    let err = render(&scene, Method::Cells, &RenderSettings::default(), &|_| {}).unwrap_err();
    assert!(matches!(err, RenderError::Unsupported(_)));
    assert!(
        err.to_string().contains("material `white` is a mirror"),
        "{err}"
    );
}

/// The seed's convex regions with a virtual doorway decide visibility by walking from region to
/// region; casting rays through the whole scene must give the same answer.
#[test]
fn regions_and_ray_casting_see_the_same_two_rooms() {
    let with_regions = load("scenes/two-rooms.json");
    assert_eq!(with_regions.regions.len(), 2);
    let text = std::fs::read_to_string(repo_path("scenes/two-rooms.json")).unwrap();
    let start = text.find("  \"regions\"").unwrap();
    let end = start + text[start..].find("],\n  \"lights\"").unwrap() + 3;
    let without = parse(&(text[..start].to_string() + &text[end..]));
    assert!(without.regions.is_empty());
    let started = std::time::Instant::now();
    let a = cells(&with_regions, 0.5, 16, 1e-4);
    let t_regions = started.elapsed();
    let started = std::time::Instant::now();
    let b = cells(&without, 0.5, 16, 1e-4);
    let t_rays = started.elapsed();
    eprintln!("two rooms: regions {t_regions:?}, ray casting {t_rays:?}");
    assert!(a.total_sum() > 0.0);
    let rel = (a.total_sum() - b.total_sum()).abs() / b.total_sum();
    assert!(rel < 1e-12, "regions and ray casting differ by {rel:e}");
    for (x, y) in a.total.iter().zip(&b.total) {
        assert!(
            (x - y).abs() <= 1e-12 * y.abs().max(1e-300) + 1e-300,
            "{x} vs {y}"
        );
    }
}

/// The cells method's time grid runs from the first emission to the window end; a fine window
/// far from time zero must be refused with the memory it would need, not abort the process.
#[test]
fn a_cells_grid_too_large_for_memory_is_refused_with_its_size() {
    let text = std::fs::read_to_string(repo_path("scenes/corner.json"))
        .unwrap()
        .replace(
            r#""bins": { "start_m": 0.0, "width_m": 0.01, "count": 600 }"#,
            r#""bins": { "start_m": 0.9999, "width_m": 1e-9, "count": 100 }"#,
        );
    assert!(text.contains("1e-9"));
    let scene = parse(&text);
    let err = render(&scene, Method::Cells, &RenderSettings::default(), &|_| {}).unwrap_err();
    assert!(matches!(err, RenderError::TooLarge(_)), "{err}");
    let message = err.to_string();
    assert!(
        message.contains("time bins from the first emission") && message.contains("GiB"),
        "{message}"
    );
}

#[test]
fn without_room_for_gather_kernels_later_bounces_still_arrive() {
    // A memory limit that holds the histograms (about 4 MB here) but not the gather kernels
    // (about 4 MB more, which may take a quarter of the limit): bounces 3 and up are then read
    // off the patch each eye sample lands on, and I_2 must still come from the lights through
    // the quarter receivers (a version that tied them to the gather lost bounce 3 entirely).
    let scene = load("scenes/corner.json");
    let settings = RenderSettings {
        cell_size_m: 0.25,
        eye_grid: 32,
        tolerance: 1e-6,
        max_bounces: 8,
        memory_limit_bytes: 8 << 20,
        ..Default::default()
    };
    let lean = render(&scene, Method::Cells, &settings, &|_| {})
        .expect("cells render")
        .0;
    let text =
        std::fs::read_to_string(repo_path("docs/convergence/corner-reference.json")).unwrap();
    let reference =
        tprf::output::parse_tprf_json(std::path::Path::new("corner-reference.json"), &text)
            .unwrap();
    // The fallback dates each sample's later bounces from its patch's centre, a first-order
    // error, but their energy must be there: within 5% per bounce (measured in the comments).
    for k in 3..=4 {
        let ratio = lean.layer_sum(k) / reference.layer_sum(k);
        assert!(
            (ratio - 1.0).abs() < 0.05,
            "bounce {k}: {ratio} of the reference's"
        );
    }
}

#[test]
fn the_bound_is_named_for_what_it_covers() {
    // The bound covers the bounces of the discretised transfer only: the result's note and the
    // `check --method cells` summary say so, and do not call it certified.
    let scene = load("scenes/corner.json");
    let note = cells(&scene, 0.5, 4, 0.05).left_out.note;
    assert!(
        note.contains("a bound on the remaining bounces of the discretised (tessellated) transfer")
            && note.contains("the error of the gathers and of the tessellation is not bounded")
            && !note.contains("certified"),
        "{note}"
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tprf"))
        .args(["check", repo_path("scenes/corner.json").to_str().unwrap()])
        .args(["--method", "cells"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let summary =
        String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(
        summary
            .contains("bound on the remaining bounces of the discretised (tessellated) transfer")
            && summary.contains("gather and tessellation error not bounded")
            && !summary.contains("certified"),
        "{summary}"
    );
}
