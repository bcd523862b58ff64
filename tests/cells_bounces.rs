//! How many bounces the cells solver computes: `--max-bounces K` (RenderSettings::last_bounce)
//! stops it at bounce K with a bound that covers the bounces left out, and a window too short
//! for light scattered twice is solved with bounce 1 alone.
//!
//! The corner (scenes/corner.json) has its light and eye at (0.5, 0, 0.5) over the floor z = 0
//! and the wall x = 1: a path floor -> wall or wall -> floor is shortest through the corner line's
//! point (1, 0, 0), 2 sqrt(0.5) = 1.41421 m (the path length is convex in the two points and
//! grows leaving that point in either direction), while once-scattered light arrives from 1 m.

mod common;

use common::{parse, repo_path};
use tprf::render::{Method, RenderSettings, render};
use tprf::scene::Scene;
use tprf::tprf::Tprf;

/// The shortest path light -> floor -> wall -> eye in the corner, metres (see the module note).
const CORNER_TWICE_SCATTERED_M: f64 = 1.414_213_562;

/// The corner with `count` bins of 1 cm from 0 m (the file's window has 600).
fn corner_with_bins(count: usize) -> Scene {
    let text = std::fs::read_to_string(repo_path("scenes/corner.json")).unwrap();
    let bins = r#""bins": { "start_m": 0.0, "width_m": 0.01, "count": 600 }"#;
    assert!(text.contains(bins), "scenes/corner.json's bins changed");
    parse(&text.replace(
        bins,
        &format!(r#""bins": {{ "start_m": 0.0, "width_m": 0.01, "count": {count} }}"#),
    ))
}

fn cells(scene: &Scene, last_bounce: Option<usize>, tolerance: f64) -> (Tprf, Vec<String>) {
    let settings = RenderSettings {
        cell_size_m: 0.25,
        eye_grid: 16,
        tolerance,
        max_bounces: 8,
        last_bounce,
        ..Default::default()
    };
    let (tprf, stats) = render(scene, Method::Cells, &settings, &|_| {}).expect("cells render");
    let phases = stats
        .phases
        .iter()
        .map(|(name, _)| name.to_string())
        .collect();
    (tprf, phases)
}

fn layer_sum(t: &Tprf, k: usize) -> f64 {
    t.layers[k].iter().sum()
}

#[test]
fn a_window_too_short_for_two_scatterings_is_solved_with_bounce_1() {
    // Window ends 1.40 m: 1% short of the shortest twice-scattered path.
    let short = corner_with_bins(140);
    assert!(1.40 < CORNER_TWICE_SCATTERED_M);
    let (one, phases) = cells(&short, None, 1e-9);
    assert!(
        one.left_out.note.contains("1 bounce computed"),
        "expected one bounce: {}",
        one.left_out.note
    );
    assert!(
        !phases.iter().any(|p| p == "links"),
        "a one-bounce render builds no transfer: {phases:?}"
    );
    assert_eq!(one.left_out.energy_bound, Some(0.0));
    // The full series on a longer window (2 m) over the same first 140 bins: the same result,
    // bin by bin, to rounding (bounces 0 and 1 are the same computation, but a kernel cut by the
    // shorter window's end sums its weights in another order: 3e-11 of the last bin; bounces 2
    // and up put nothing before 1.41 m).
    let (full, full_phases) = cells(&corner_with_bins(200), None, 1e-9);
    assert!(full_phases.iter().any(|p| p == "links"));
    let later: f64 = (2..full.layers.len())
        .map(|k| full.layers[k][140..].iter().sum::<f64>())
        .sum();
    assert!(later > 0.0, "the long window holds light scattered twice");
    let peak = full.total.iter().fold(0.0, |a: f64, &b| a.max(b));
    for (bin, (a, b)) in one.total.iter().zip(&full.total[..140]).enumerate() {
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1e-6 * peak),
            "bin {bin}: one bounce {a:e}, full series {b:e}"
        );
    }
    let (sum_one, sum_full) = (one.total_sum(), full.total[..140].iter().sum::<f64>());
    assert!(sum_one > 0.0);
    assert!((sum_one - sum_full).abs() <= 1e-9 * sum_full);
}

#[test]
fn a_window_that_light_scattered_twice_can_reach_gets_bounce_2() {
    // Window ends 1.43 m, 1% past the shortest twice-scattered path: the search must not rule
    // it out, and the series must find bounce 2 inside the window.
    let (t, phases) = cells(&corner_with_bins(143), None, 1e-9);
    assert!(1.43 > CORNER_TWICE_SCATTERED_M);
    assert!(phases.iter().any(|p| p == "links"), "{phases:?}");
    assert!(
        layer_sum(&t, 2) > 0.0,
        "bounce 2 arrives between 1.414 and 1.43 m: {}",
        t.left_out.note
    );
}

#[test]
fn max_bounces_stops_the_corner_with_a_bound_covering_the_rest() {
    let scene = corner_with_bins(600);
    let (full, _) = cells(&scene, None, 1e-9);
    let full_sum = full.total_sum();
    for last in [0, 1, 2, 3] {
        let (cut, phases) = cells(&scene, Some(last), 1e-9);
        for k in last + 1..cut.layers.len() {
            assert_eq!(
                layer_sum(&cut, k),
                0.0,
                "--max-bounces {last}: bounce {k} was computed"
            );
        }
        for k in 0..=last {
            let (a, b) = (layer_sum(&cut, k), layer_sum(&full, k));
            assert!(
                (a - b).abs() <= 1e-12 * full_sum,
                "--max-bounces {last}: bounce {k} is {a:e}, the full series has {b:e}"
            );
        }
        let missing = full_sum - cut.total_sum();
        let bound = cut
            .left_out
            .energy_bound
            .unwrap_or_else(|| panic!("--max-bounces {last}: the corner contracts, so a bound"));
        assert!(
            missing > 0.0,
            "--max-bounces {last}: bounces past it carry light"
        );
        assert!(
            missing <= bound,
            "--max-bounces {last}: left out {missing:e}, more than the bound {bound:e}"
        );
        assert!(
            cut.left_out
                .note
                .contains(&format!("bounces 0 to {last} computed")),
            "{}",
            cut.left_out.note
        );
        if last <= 1 {
            assert!(
                !phases.iter().any(|p| p == "gathers"),
                "--max-bounces {last} gathers nothing: {phases:?}"
            );
        }
    }
}
