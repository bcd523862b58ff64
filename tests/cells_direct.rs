//! The cells solver's direct light (bounces 0 and 1) refines each pixel's grid of eye directions
//! only until the error estimate of its last grids (plain or extrapolated) is within --tol, on scenes/tmf8820-plane.json (nine zones
//! over a plane: one bounce, a smooth integrand). Checked against the fixed budget it replaced
//! (the refinement cap for every pixel, which `--tol 0` reproduces: no two grids agree within
//! nothing) and against the path tracer, with z scores from the path tracer's variance.

mod common;

use common::load;
use tprf::render::{Method, RenderSettings, render};
use tprf::tprf::Tprf;

fn plane_cells(tolerance: f64) -> Tprf {
    let scene = load("scenes/tmf8820-plane.json");
    let settings = RenderSettings {
        tolerance,
        max_bounces: 1,
        ..Default::default()
    };
    render(&scene, Method::Cells, &settings, &|_| {})
        .expect("cells render")
        .0
}

fn pixel(t: &Tprf, p: usize) -> &[f64] {
    let count = t.axis.count;
    &t.total[p * count..(p + 1) * count]
}

#[test]
fn the_refined_direct_light_agrees_with_the_fixed_budget_within_the_tolerance() {
    let tolerance = 1e-4;
    let adaptive = plane_cells(tolerance);
    let fixed = plane_cells(0.0);
    for p in 0..adaptive.pixels.count() {
        let (a, f) = (pixel(&adaptive, p), pixel(&fixed, p));
        let l1: f64 = a.iter().zip(f).map(|(a, f)| (a - f).abs()).sum();
        let mass: f64 = f.iter().sum();
        assert!(mass > 0.0, "zone {p} sees the plane");
        // Printed for BENCHMARKS.md (`-- --nocapture`).
        eprintln!(
            "zone {p}: relative L1 {:.2e} against the fixed budget",
            l1 / mass
        );
        // The accepted grid's error estimate (for its extrapolated histograms: their change from
        // the grid before, over the ratio of the last two changes minus one, third order at
        // most; see direct.rs) is within `tolerance`; against the cap's plain grid the eight outer
        // zones, kept at grid 64, differ by 7.4e-6 to 6.9e-5 and the centre, kept at 128, by
        // 4.1e-6 (measured at cells2's first commit from `tprf render --eye-grid 64` and
        // `--tol 0` outputs, in the eye's bins).
        assert!(
            l1 <= tolerance * mass,
            "zone {p}: relative L1 {:e} against the fixed budget",
            l1 / mass
        );
    }
}

#[test]
fn the_refined_direct_light_agrees_with_the_path_tracer() {
    let scene = load("scenes/tmf8820-plane.json");
    let cells = plane_cells(1e-4);
    let settings = RenderSettings {
        samples: 1 << 20,
        seed: 5,
        max_bounces: 1,
        ..Default::default()
    };
    let path = render(&scene, Method::Path, &settings, &|_| {})
        .expect("path render")
        .0;
    let count = path.axis.count;
    for p in 0..path.pixels.count() {
        let span = p * count..(p + 1) * count;
        let c: f64 = cells.total[span.clone()].iter().sum();
        let m: f64 = path.total[span.clone()].iter().sum();
        // The path tracer's sigma from the variance of the pixel's sum (its own samples); the
        // cells' stated error is the tolerance of the pixel's mass (its error estimate met it
        // in L1, which bounds the change of the sum). Measured with the extrapolation (printed
        // with `-- --nocapture`): within 3.3e-8 relative, |z| <= 1.7 (before it: 1e-6 relative
        // at a sigma of 3e-8 relative; the stratified sampler is nearly exact on a plane).
        let sigma = path.pixel_sum_variance[p].sqrt();
        let stated = 1e-4 * c;
        eprintln!(
            "zone {p}: cells / path - 1 = {:+.2e}, z = {:.2}",
            c / m - 1.0,
            (c - m) / sigma
        );
        assert!(
            (c - m).abs() <= stated + 4.5 * sigma,
            "zone {p}: cells {c:e}, path {m:e} (sigma {sigma:e}, z = {:.2}, relative {:+.2e})",
            (c - m) / sigma,
            c / m - 1.0
        );
    }
}
