//! Scale: a small patch seen from a kilometre away in picosecond bins and the same test shrunk to
//! millimetres in femtosecond bins (arrival exact to the bin, value against its closed form), and
//! the plane of `scenes/plane.json` with a window of a million bins.

use super::{Case, Report, num, path, scene, z_score};
use crate::render::analytic;
use crate::units::SPEED_OF_LIGHT_M_PER_S;
use std::f64::consts::PI;

pub(super) fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "kilometre-picosecond",
            invariant: "a 1 mm patch 990 m from light and eye: all energy in the one 1 ps bin holding (d1 + d2) / c computed in f64, value equal to rho I cos1 A cos2 / (pi d1^2 d2^2) within 4 sigma",
            run: kilometre,
        },
        Case {
            name: "millimetre-femtosecond",
            invariant: "the patch test shrunk 1000 times (1 um patch, 1.4 mm away, 1 fs bins): exact bin, value within 4 sigma of the closed form",
            run: millimetre,
        },
        Case {
            name: "million-bins",
            invariant: "scenes/plane.json with 10^6 bins over the same 2.2 m: window total within 4.5 sigma of the closed form, no light outside [2h, 2h / cos 60], 1000-bin groups within 5 sigma, result memory as planned",
            run: million_bins,
        },
    ]
}

/// A square patch of side `patch_m` (albedo 1) at the origin in z = 0, an isotropic point light of
/// 1 J/sr at (-a, 0, a) and an isotropic eye at (a, 0, a) looking at the patch with a cone of
/// `cone_deg`; `count` bins of `width_s` from `start_s`.
///
/// The path light -> x -> eye is stationary at the patch centre along the patch (the gradient of
/// d1 + d2 there is normal to it), so over the patch it varies only at second order,
/// patch^2 / (4 d): 1e-10 m at the kilometre, 1e-13 m at the millimetre, far inside a bin.
fn patch_scene(
    a: f64,
    patch_m: f64,
    cone_deg: f64,
    start_s: f64,
    width_s: f64,
    count: usize,
) -> String {
    let h = 0.5 * patch_m;
    format!(
        r#"{{
        "materials": {{ "m": {{ "type": "lambertian", "albedo": 1.0 }} }},
        "shapes": [ {{ "type": "quad", "corner": [{mh}, {mh}, 0], "edge_u": [{p}, 0, 0], "edge_v": [0, {p}, 0], "material": "m" }} ],
        "lights": [ {{ "type": "point", "position": [{ma}, 0, {a}], "intensity_j_per_sr": 1.0 }} ],
        "eye": {{ "position": [{a}, 0, {a}], "look_at": [0, 0, 0], "up": [0, 0, 1],
                 "field_of_view": {{ "type": "cone", "half_angle_deg": {cone} }}, "response": "isotropic",
                 "bins": {{ "start_s": {start}, "width_s": {width}, "count": {count} }} }}
    }}"#,
        mh = num(-h),
        p = num(patch_m),
        ma = num(-a),
        a = num(a),
        cone = num(cone_deg),
        start = num(start_s),
        width = num(width_s),
    )
}

/// The patch test at half-distance `a` (light and eye at sqrt(2) a from the patch).
#[allow(clippy::too_many_arguments)]
fn patch_case(
    r: &mut Report,
    name: &str,
    a: f64,
    patch_m: f64,
    cone_deg: f64,
    width_s: f64,
    samples: u64,
    seed: u64,
) -> Result<(), String> {
    // The arrival time, independently of the renderer: d1 + d2 between the exact f64 positions
    // the scene text holds, over c, in seconds.
    let (light, eye) = ([-a, 0.0, a], [a, 0.0, a]);
    let norm = |p: [f64; 3]| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    let (d1, d2) = (norm(light), norm(eye));
    let arrival_s = (d1 + d2) / SPEED_OF_LIGHT_M_PER_S;
    // A window of 40 bins with the arrival in the middle of bin 20: an error of half a bin (0.15 mm
    // of path at the kilometre, 0.15 um at the millimetre) moves it.
    let count = 40;
    let start_s = arrival_s - 20.5 * width_s;
    let x = (arrival_s - start_s) / width_s;
    let expected = x.floor() as usize;
    let inside = x - x.floor();
    r.check((0.25..0.75).contains(&inside), || {
        format!("ill-posed case: the arrival is at {inside:.3} of its bin, too near an edge")
    });
    let s = scene(
        name,
        &patch_scene(a, patch_m, cone_deg, start_s, width_s, count),
    )?;
    let t = path(&s, samples, seed, 2)?;
    r.sane("path", &t);
    let stray: Vec<usize> = (0..count)
        .filter(|&b| b != expected && t.total[b] != 0.0)
        .collect();
    r.check(stray.is_empty(), || {
        format!("energy in bins {stray:?}, expected bin {expected} only")
    });
    r.check(t.total[expected] > 0.0, || {
        format!("nothing arrived in bin {expected}")
    });
    for layer in [0, 2, 3] {
        r.check(t.layer_sum(layer) == 0.0, || {
            format!(
                "layer {layer} holds {:e}: the patch scatters once",
                t.layer_sum(layer)
            )
        });
    }
    // Radiance rho I cos1 / (pi d1^2) over the patch's solid angle A cos2 / d2^2, to first order
    // in the patch size (relative error (patch / d)^2).
    let (cos1, cos2) = (a / d1, a / d2);
    let truth = (1.0 / PI) * cos1 / (d1 * d1) * (patch_m * patch_m * cos2 / (d2 * d2));
    let z = z_score(t.total[expected], truth, t.total_variance_at(expected));
    r.figure(format!(
        "arrival {arrival_s:.15e} s in bin {expected} at {inside:.2} of it, all energy there; value {:.6e} vs {truth:.6e} (z = {z:.2})",
        t.total[expected]
    ));
    r.check(z.abs() < 4.0, || format!("value is {z:.2} sigma off"));
    Ok(())
}

/// Light and eye 990 m from a 1 mm patch, 1 ps bins (0.3 mm of path, 3e-7 of the path length:
/// an f32 anywhere in the path length, 6e-8 relative, would be visible). The cone of 1e-4 degrees
/// (1.7 urad) holds the patch (0.6 urad across) and sends 7% of the eye's samples onto it.
fn kilometre(r: &mut Report) -> Result<(), String> {
    patch_case(
        r,
        "kilometre-picosecond",
        700.0,
        1e-3,
        1e-4,
        1e-12,
        1 << 20,
        21,
    )
}

/// `a_small_patch_arrives_in_exactly_the_right_bin` of tests/physics.rs shrunk 1000 times:
/// a 1 um patch, light and eye at (-+1, 0, 1) mm, bins of 1 fs (0.3 um of path).
fn millimetre(r: &mut Report) -> Result<(), String> {
    patch_case(
        r,
        "millimetre-femtosecond",
        1e-3,
        1e-6,
        0.05,
        1e-15,
        1 << 20,
        22,
    )
}

/// The plane with 1 000 000 bins of 2.2 um over the original window [1.9, 4.1) m.
fn million_bins(r: &mut Report) -> Result<(), String> {
    let count = 1_000_000usize;
    let width_m = 2.2 / count as f64;
    let text = format!(
        r#"{{
        "description": "scenes/plane.json with a million bins",
        "materials": {{ "paper": {{ "type": "lambertian", "albedo": 0.5 }} }},
        "shapes": [ {{ "type": "quad", "corner": [-20, -20, 0], "edge_u": [40, 0, 0], "edge_v": [0, 40, 0], "material": "paper" }} ],
        "lights": [ {{ "type": "point", "position": [0, 0, 1], "energy_j": 1.0 }} ],
        "eye": {{ "position": [0, 0, 1], "direction": [0, 0, -1], "up": [0, 1, 0],
                 "field_of_view": {{ "type": "cone", "half_angle_deg": 60 }}, "response": "flat",
                 "bins": {{ "start_m": 1.9, "width_m": {w}, "count": {count} }} }}
    }}"#,
        w = num(width_m)
    );
    let s = scene("million-bins", &text)?;
    let max_bounces = 1;
    let t = path(&s, 1 << 18, 31, max_bounces)?;
    r.sane("path", &t);
    // Memory: the result holds exactly what the scene check plans for, and that is modest.
    let values: usize = t.layers.iter().map(Vec::len).sum::<usize>() + t.total.len();
    let errors: usize = t.layer_error.iter().map(Vec::len).sum::<usize>() + t.total_error.len();
    let held_bytes = values * std::mem::size_of::<f64>() + errors * std::mem::size_of::<f32>();
    let planned = crate::tprf::Tprf::bytes_needed(count as u128, 1, max_bounces);
    r.check(held_bytes as u128 <= planned, || {
        format!("the result holds {held_bytes} bytes, more than the {planned} planned")
    });
    r.check(held_bytes <= 128 << 20, || {
        format!("the result holds {held_bytes} bytes")
    });
    let truth = analytic::plane_flat(&t.axis, 0.5, 1.0 / (4.0 * PI), 1.0, 60f64.to_radians());
    let truth_sum: f64 = truth.iter().sum();
    let z = z_score(t.total_sum(), truth_sum, t.total_sum_variance());
    r.check(z.abs() < 4.5, || {
        format!("window total is {z:.2} sigma off")
    });
    // Light only between 2h = 2 m and 2h / cos 60 = 4 m: every bin the closed form says is empty
    // (entirely outside) must be exactly zero.
    let stray = truth
        .iter()
        .zip(&t.total)
        .filter(|(tr, v)| **tr == 0.0 && **v != 0.0)
        .count();
    r.check(stray == 0, || {
        format!("{stray} bins outside [2, 4] m hold energy")
    });
    // Groups of 1000 bins (2.2 mm) against the closed form, with the summed bin variances (each
    // path lands in one bin: they bound the group's variance from above).
    let group = 1000;
    let group_truth: Vec<f64> = truth.chunks(group).map(|c| c.iter().sum()).collect();
    let floor = 1e-3 * group_truth.iter().fold(0.0f64, |m, &x| m.max(x));
    let mut worst = 0.0f64;
    let mut groups = 0;
    for (g, &gt) in group_truth.iter().enumerate() {
        if gt < floor {
            continue;
        }
        let range = g * group..((g + 1) * group).min(count);
        let est: f64 = t.layers[1][range.clone()].iter().sum();
        let var: f64 = range.map(|i| t.layer_variance_at(1, i)).sum();
        worst = worst.max(z_score(est, gt, var).abs());
        groups += 1;
    }
    r.check(worst < 5.0, || {
        format!("a 1000-bin group is {worst:.2} sigma off")
    });
    r.figure(format!(
        "total {:.6e} vs {truth_sum:.6e} (z = {z:.2}); {groups} groups, max |z| {worst:.2}; result {:.0} MiB",
        t.total_sum(),
        held_bytes as f64 / (1 << 20) as f64
    ));
    Ok(())
}
