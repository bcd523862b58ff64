//! Surfaces that meet, nearly coincide or are lit at grazing incidence: the corner of two quads
//! sharing an edge (the 1/r^2 geometry term at the edge), two parallel quads 1e-7 m apart with
//! the light and the eye between them, and a point light 1e-4 m above a plane seen far away.

use super::{Case, Report, cells, layer_sum_variance, num, path, scene, z_score};
use crate::render::analytic;
use std::f64::consts::PI;

pub(super) fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "touching-corner",
            invariant: "two quads sharing an edge (scenes/corner.json), cells at 0.125 m: nothing before the earliest arrival (1 m) beyond rounding (1e-12 of the brightest bin), total within 1% of the path tracer's, no bin above 10 x its bin + 5 sigma, halving the patches moves the total < 0.5%",
            run: corner,
        },
        Case {
            name: "coincident-1e-7",
            invariant: "light and isotropic eye between two parallel quads 1e-7 m apart: bounce 1 is rho I / (2 h1^2) + rho I / (2 h2^2) with the plane's time profile (path: total within 4.5 sigma, bins within 5; cells: total within 0.5%)",
            run: coincident,
        },
        Case {
            name: "grazing-light",
            invariant: "point light 1e-4 m above a plane, lit region seen 10 m away (incidence 89.9994 deg): path total within 4.5 sigma of a 2-D Gauss-Legendre quadrature of the closed-form radiance, cells within 1e-5",
            run: grazing,
        },
    ]
}

/// `scenes/corner.json`: floor z = 0 and wall x = 1 of albedo 0.8 sharing the edge x = 1, z = 0.
pub(super) fn corner_text(albedo: f64, light: &str) -> String {
    format!(
        r#"{{
        "materials": {{ "white": {{ "type": "lambertian", "albedo": {albedo} }} }},
        "shapes": [
            {{ "type": "quad", "corner": [-1, -1, 0], "edge_u": [2, 0, 0], "edge_v": [0, 2, 0], "material": "white" }},
            {{ "type": "quad", "corner": [1, -1, 0], "edge_u": [0, 2, 0], "edge_v": [0, 0, 2], "material": "white" }}
        ],
        "lights": [ {{ "type": "point", "position": [0.5, 0, 0.5], {light} }} ],
        "eye": {{ "position": [0.5, 0, 0.5], "look_at": [1, 0, 0], "up": [0, 0, 1],
                 "field_of_view": {{ "type": "frustum", "width_deg": 90, "height_deg": 90 }},
                 "response": "radiance",
                 "bins": {{ "start_m": 0.0, "width_m": 0.01, "count": 600 }} }}
    }}"#,
        albedo = num(albedo)
    )
}

/// The corner with the cells method at 0.125 m patches: patches meet along the shared edge, where
/// the point-to-polygon form factor of a neighbour tends to its 1/r^2 singularity. Bounded form
/// factors show in the results: the whole window agrees with the path tracer (measured 0.05%,
/// tests/cells.rs), no bin runs away from it, and halving the patches (0.25 -> 0.125 m, centres
/// twice as close to the edge) moves the total little. Light and eye sit 0.5 m from both planes,
/// so nothing can arrive before 1 m of path.
fn corner(r: &mut Report) -> Result<(), String> {
    let s = scene(
        "touching-corner",
        &corner_text(0.8, r#""intensity_j_per_sr": 1.0"#),
    )?;
    let det = cells(&s, 0.125, 64, 1e-6, 8)?;
    let coarse = cells(&s, 0.25, 64, 1e-6, 8)?;
    let mc = path(&s, 1 << 20, 41, 8)?;
    r.sane("cells", &det);
    r.sane("cells at 0.25 m", &coarse);
    r.sane("path", &mc);
    let rel = det.total_sum() / mc.total_sum() - 1.0;
    let sigma = mc.total_sum_variance().sqrt() / mc.total_sum();
    r.check(rel.abs() < 0.01, || {
        format!("cells total {:.3}% off the path tracer's", 100.0 * rel)
    });
    let refined = det.total_sum() / coarse.total_sum() - 1.0;
    r.check(refined.abs() < 5e-3, || {
        format!(
            "halving the patches moved the total by {:.3}%",
            100.0 * refined
        )
    });
    // Where a bin's light comes from, for the messages.
    let describe = |t: &crate::tprf::Tprf, b: usize| {
        let (layer, _) = (0..t.layer_count())
            .map(|k| (k, t.layers[k][b]))
            .fold((0, 0.0), |best, x| if x.1 > best.1 { x } else { best });
        let next = t.total[b + 1..]
            .iter()
            .find(|&&v| v > 0.0)
            .copied()
            .unwrap_or(0.0);
        format!(
            "bin {b} [{:.2}, {:.2}) m holds {:.3e} (mostly bounce {layer}; {:.1e} of the next lit bin)",
            t.axis.bin_start_m(b),
            t.axis.bin_start_m(b + 1),
            t.total[b],
            t.total[b] / next
        )
    };
    // Causality: the shortest path is 0.5 m out and 0.5 m back.
    let earliest_m = 1.0;
    // Rounding in a delay kernel's CDF can leave ~1e-16 of a bin's neighbour in the bin before
    // the onset; anything above 1e-12 of the brightest bin would be light arriving too early.
    let brightest = det.total.iter().copied().fold(0.0, f64::max);
    let early: Vec<usize> = (0..det.total.len())
        .filter(|&b| det.axis.bin_start_m(b + 1) <= earliest_m && det.total[b] > 1e-12 * brightest)
        .collect();
    r.check(early.is_empty(), || {
        format!(
            "light before the earliest possible arrival ({earliest_m} m): {}",
            describe(&det, early[0])
        )
    });
    let mut runaway = Vec::new();
    let mut worst = 0.0f64;
    for b in 0..det.total.len() {
        if det.axis.bin_start_m(b + 1) <= earliest_m {
            continue;
        }
        let limit = 10.0 * mc.total[b] + 5.0 * mc.total_std_error(b);
        if det.total[b] > limit {
            runaway.push(b);
        }
        if mc.total[b] > 0.0 {
            worst = worst.max(det.total[b] / mc.total[b]);
        }
    }
    r.check(runaway.is_empty(), || {
        format!(
            "{} bins above 10 x the path tracer's + 5 sigma, first {} against {:.3e}",
            runaway.len(),
            describe(&det, runaway[0]),
            mc.total[runaway[0]]
        )
    });
    r.figure(format!(
        "totals cells {:.5} path {:.5} ({:+.3}%, path sigma {:.3}%); 0.25 -> 0.125 m patches {:+.3}%; largest bin ratio cells/path {worst:.2}",
        det.total_sum(),
        mc.total_sum(),
        100.0 * rel,
        100.0 * sigma,
        100.0 * refined
    ));
    Ok(())
}

/// Two 2 m x 2 m quads of albedo 0.5 at z = 0 and z = 1e-7, the point light (1 J/sr) and the
/// isotropic full-sphere eye together at z = 4e-8 between them. Each quad is, to the eye, an
/// infinite plane under a co-located light and eye (the edges are 10^7 gap widths away; the other
/// quad hides nothing of it), so bounce 1 is the sum of two planes' closed forms
/// (`analytic::plane_isotropic`) at heights h1 = 4e-8 and h2 = 6e-8: rho I / (2 h^2) each,
/// arriving from 2h on with density 32 rho I h^2 / l^5.
fn coincident(r: &mut Report) -> Result<(), String> {
    let (gap, z) = (1e-7, 4e-8);
    let (h1, h2) = (z, gap - z);
    let (rho, intensity) = (0.5, 1.0);
    let text = format!(
        r#"{{
        "materials": {{ "m": {{ "type": "lambertian", "albedo": {rho} }} }},
        "shapes": [
            {{ "type": "quad", "corner": [-1, -1, 0], "edge_u": [2, 0, 0], "edge_v": [0, 2, 0], "material": "m" }},
            {{ "type": "quad", "corner": [-1, -1, {g}], "edge_u": [2, 0, 0], "edge_v": [0, 2, 0], "material": "m" }}
        ],
        "lights": [ {{ "type": "point", "position": [0.1, 0.2, {z}], "intensity_j_per_sr": {intensity} }} ],
        "eye": {{ "position": [0.1, 0.2, {z}], "direction": [1, 0, 0], "up": [0, 0, 1],
                 "field_of_view": {{ "type": "cone", "half_angle_deg": 180 }}, "response": "isotropic",
                 "bins": {{ "start_m": 0.0, "width_m": 1.3e-8, "count": 800 }} }}
    }}"#,
        g = num(gap),
        z = num(z),
    );
    let s = scene("coincident-1e-7", &text)?;
    let mc = path(&s, 1 << 18, 51, 4)?;
    r.sane("path", &mc);
    // Within the window (l < 1.04e-5 m) the eye sees each quad within 1e-5 m of its foot point;
    // the half-angle only needs to reach past the window's end.
    let plane = |h: f64| analytic::plane_isotropic(&mc.axis, rho, intensity, h, (1.0 / h).atan());
    let truth: Vec<f64> = plane(h1)
        .iter()
        .zip(plane(h2))
        .map(|(a, b)| a + b)
        .collect();
    let truth_sum: f64 = truth.iter().sum();
    let steady = rho * intensity / (2.0 * h1 * h1) + rho * intensity / (2.0 * h2 * h2);
    let z1 = z_score(mc.layer_sum(1), truth_sum, layer_sum_variance(&mc, 1));
    r.check(z1.abs() < 4.5, || {
        format!("path bounce 1 is {z1:.2} sigma off")
    });
    let floor = 1e-3 * truth.iter().fold(0.0f64, |m, &x| m.max(x));
    let mut worst = 0.0f64;
    let mut stray = 0;
    for (b, &tr) in truth.iter().enumerate() {
        let v = mc.layers[1][b];
        if tr == 0.0 {
            stray += usize::from(v != 0.0);
        } else if tr >= floor {
            worst = worst.max(z_score(v, tr, mc.layer_variance_at(1, b)).abs());
        }
    }
    r.check(stray == 0, || {
        format!("{stray} bins before 2 h1 hold bounce-1 light")
    });
    r.check(worst < 5.0, || {
        format!("a bounce-1 bin is {worst:.2} sigma off")
    });
    r.check(mc.layer_sum(0) == 0.0, || {
        "light seen directly from a point light".to_string()
    });
    r.figure(format!(
        "bounce 1: path {:.6e} vs {truth_sum:.6e} in the window (z = {z1:.2}, max bin |z| {worst:.2}; {steady:.4e} in all)",
        mc.layer_sum(1)
    ));
    // The cells method: the eye's first bounce is evaluated exactly at each of its 64 x 64
    // directions; what it misses is quadrature error of the eye grid over |cos|^3 (measured
    // below 0.1%). It runs on 1 mm bins over [0, 1 cm), which hold all but (2 h / 1 cm)^4 = 1e-20
    // of bounce 1: at the path tracer's 13 nm bins its delay kernels, as long as a patch's delay
    // spread over the bin width (0.5 m / 13 nm = 4e7 weights each, for every eye sample and lit
    // patch in a batch), exhaust memory (reported as a bug, not asserted here: it aborts the process).
    let coarse = scene(
        "coincident-1e-7-coarse-bins",
        &text.replace(
            r#""bins": { "start_m": 0.0, "width_m": 1.3e-8, "count": 800 }"#,
            r#""bins": { "start_m": 0.0, "width_m": 1e-3, "count": 10 }"#,
        ),
    )?;
    r.check(coarse.eye.axis.width_m == 1e-3, || {
        "the coarse-bin variant was not made".to_string()
    });
    let det = cells(&coarse, 0.5, 64, 1e-4, 4)?;
    r.sane("cells", &det);
    let rel = det.layer_sum(1) / steady - 1.0;
    r.check(rel.abs() < 5e-3, || {
        format!(
            "cells bounce 1 {:.4e} is {:.3}% off",
            det.layer_sum(1),
            100.0 * rel
        )
    });
    // Later bounces are reported, not checked: the light sits 4e-8 m from patches of 0.5 m, so
    // the patch-averaged radiosity cannot resolve where bounce 1 lands (within ~1e-7 m of the
    // foot point), and bounce 2 at the eye comes out many orders of magnitude low.
    let mc_coarse = path(&coarse, 1 << 16, 52, 4)?;
    r.sane("path on 1 mm bins", &mc_coarse);
    let later = |t: &crate::tprf::Tprf| (2..t.layer_count()).map(|k| t.layer_sum(k)).sum::<f64>();
    r.figure(format!(
        "cells bounce 1 {:+.3}%; bounces >= 2 (not checked, below the tessellation's resolution): cells {:.2e}, path {:.2e}",
        100.0 * rel,
        later(&det),
        later(&mc_coarse)
    ));
    Ok(())
}

/// A 40 m x 40 m plane of albedo 0.5, a 1 J/sr point light 1e-4 m above the origin, and a flat
/// eye 1 m above (10, 0, 0) looking down with a 30 degree cone: every point it sees is lit at
/// cos(incidence) = h / r, about 1e-5.
fn grazing(r: &mut Report) -> Result<(), String> {
    let (rho, intensity, h) = (0.5, 1.0, 1e-4);
    let (distance, height, half_angle) = (10.0, 1.0, 30f64.to_radians());
    let text = format!(
        r#"{{
        "materials": {{ "m": {{ "type": "lambertian", "albedo": {rho} }} }},
        "shapes": [ {{ "type": "quad", "corner": [-20, -20, 0], "edge_u": [40, 0, 0], "edge_v": [0, 40, 0], "material": "m" }} ],
        "lights": [ {{ "type": "point", "position": [0, 0, {h}], "intensity_j_per_sr": {intensity} }} ],
        "eye": {{ "position": [{distance}, 0, {height}], "direction": [0, 0, -1], "up": [0, 1, 0],
                 "field_of_view": {{ "type": "cone", "half_angle_deg": 30 }}, "response": "flat",
                 "bins": {{ "start_m": 10.0, "width_m": 0.01, "count": 250 }} }}
    }}"#,
        h = num(h)
    );
    let s = scene("grazing-light", &text)?;
    let truth = grazing_reference(rho, intensity, h, distance, height, half_angle, 48);
    let check_quadrature = grazing_reference(rho, intensity, h, distance, height, half_angle, 24);
    let quadrature_error = (truth / check_quadrature - 1.0).abs();
    r.check(quadrature_error < 1e-9, || {
        format!("the reference quadrature has not converged ({quadrature_error:e})")
    });
    let mc = path(&s, 1 << 18, 61, 2)?;
    r.sane("path", &mc);
    let z = z_score(mc.total_sum(), truth, mc.total_sum_variance());
    r.check(z.abs() < 4.5, || {
        format!("path total is {z:.2} sigma off the reference")
    });
    r.check(mc.total_sum() > 0.0, || "no light arrived".to_string());
    // Cells: first bounce exact at each of 64 x 64 eye directions (16 patches of 10 m in one
    // plane, none of which sees another).
    let det = cells(&s, 10.0, 64, 1e-4, 2)?;
    r.sane("cells", &det);
    let rel = det.total_sum() / truth - 1.0;
    // Measured 5e-8: the midpoint rule on a smooth, slowly varying integrand.
    r.check(rel.abs() < 1e-5, || {
        format!("cells total {rel:e} relative off the reference")
    });
    r.figure(format!(
        "reference {truth:.9e} (quadrature 48 vs 24 nodes: {quadrature_error:.0e}); path {:.6e} (z = {z:.2}); cells {rel:+.1e} relative",
        mc.total_sum()
    ));
    Ok(())
}

/// The flat eye's reading over the grazing-lit plane: with x at polar coordinates (s, phi) about
/// the eye's foot point, cos(theta) d(omega) = H^2 s ds dphi / (s^2 + H^2)^2 and the radiance is
/// rho I h / (pi r^3), r the distance from x to the light. Gauss-Legendre in s (n nodes) times the
/// midpoint rule in phi (4n nodes, spectrally accurate for a periodic integrand).
fn grazing_reference(
    rho: f64,
    intensity: f64,
    h: f64,
    distance: f64,
    height: f64,
    half_angle: f64,
    n: usize,
) -> f64 {
    let s_max = height * half_angle.tan();
    let (nodes, weights) = gauss_legendre(n);
    let m = 4 * n;
    let mut sum = 0.0;
    for (x, w) in nodes.iter().zip(&weights) {
        let s = 0.5 * s_max * (x + 1.0);
        let ws = 0.5 * s_max * w;
        let eye_term = height * height * s / (s * s + height * height).powi(2);
        let mut ring = 0.0;
        for j in 0..m {
            let phi = (j as f64 + 0.5) * 2.0 * PI / m as f64;
            let (px, py) = (distance + s * phi.cos(), s * phi.sin());
            let r2 = px * px + py * py + h * h;
            ring += 1.0 / (r2 * r2.sqrt());
        }
        sum += ws * eye_term * ring * 2.0 * PI / m as f64;
    }
    rho * intensity * h / PI * sum
}

/// Nodes and weights of n-point Gauss-Legendre quadrature on [-1, 1] (Newton on P_n).
fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = vec![0.0; n];
    let mut weights = vec![0.0; n];
    for i in 0..n {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut derivative = 1.0;
        for _ in 0..100 {
            // P_n(x) and P_n'(x) by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            derivative = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let step = p1 / derivative;
            x -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        nodes[i] = x;
        weights[i] = 2.0 / ((1.0 - x * x) * derivative * derivative);
    }
    (nodes, weights)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        let (x, w) = gauss_legendre(8);
        assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
        // Degree 14 <= 2n - 1: exact.
        let i: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(14)).sum();
        assert!((i - 2.0 / 15.0).abs() < 1e-14, "{i}");
    }

    /// With the light moved to the eye (distance 0, light height = eye height) the reference must
    /// reproduce the co-located plane of docs/ground-truths.md (`analytic::plane_flat`).
    #[test]
    fn the_reference_reproduces_the_colocated_plane() {
        let (rho, i, hh) = (0.5, 1.0, 1.3);
        let half = 60f64.to_radians();
        let got = grazing_reference(rho, i, hh, 0.0, hh, half, 64);
        let axis = crate::tprf::TimeAxis::from_path_m(0.0, 0.001, 20_000);
        let want: f64 = analytic::plane_flat(&axis, rho, i, hh, half).iter().sum();
        assert!((got / want - 1.0).abs() < 1e-10, "{got} vs {want}");
    }
}
