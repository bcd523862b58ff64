//! Closed white boxes of albedo 0.99 and 0.999: the stiff cases whose Neumann series converges
//! slowly. The cells iteration must end by itself with a bound that holds, each bounce
//! must carry less than the one before, and the path tracer must agree on the first bounce.

use super::{Case, Report, cells, layer_sum_variance, path, scene, z_score};

pub(super) fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "white-box-0.99",
            invariant: "cells iteration ends by its own tolerance with a bound on the discretised transfer; bounce k <= 0.99 x 1.1 x bounce k-1, ratio -> 0.99; path tracer agrees on bounce 1 within 4.5 sigma",
            run: white_box_099,
        },
        Case {
            name: "white-box-0.999",
            invariant: "an early stop's missing energy (a run to the window's end minus it) is non-negative and below the early run's bound; bounce ratio -> 0.999",
            run: white_box_0999,
        },
    ]
}

/// The cube [-1, 1]^3 of one Lambertian material with a point light and an isotropic full-sphere
/// eye inside (the positions of `scenes/white-box.json`), bins of `width_m` from 0.
fn white_box(albedo: f64, width_m: f64, count: usize) -> String {
    format!(
        r#"{{
        "description": "closed box of albedo {albedo}",
        "materials": {{ "white": {{ "type": "lambertian", "albedo": {albedo} }} }},
        "shapes": [ {{ "type": "cube", "material": "white" }} ],
        "lights": [ {{ "type": "point", "position": [0.3, -0.2, 0.1], "energy_j": 1.0 }} ],
        "eye": {{ "position": [-0.5, 0.2, -0.3], "direction": [0, 0, 1], "up": [0, 1, 0],
                 "field_of_view": {{ "type": "cone", "half_angle_deg": 180 }}, "response": "isotropic",
                 "bins": {{ "start_m": 0.0, "width_m": {width_m}, "count": {count} }} }}
    }}"#
    )
}

/// Bounce layers computed separately in the box cases.
const BOX_LAYERS: usize = 16;
/// How much more than `albedo` times the previous bounce a bounce may carry at the eye. The flux
/// leaving the walls shrinks by exactly the albedo per bounce in a closed box, but the fluence at
/// one point need not: the first bounces are uneven (the light is off-centre), and bounce 2 at
/// the eye measured 1.04 x bounce 1 at 1 m patches (1.07 at 0.5 m), i.e. 1.05 x 0.99.
const LAYER_SLACK: f64 = 1.1;

/// Check that bounce k <= albedo x slack x bounce k - 1 for k = 2..=BOX_LAYERS, and that the
/// ratio of the last two separate layers has converged to the albedo: the uniform radiosity is
/// the transfer's dominant eigenvector in a closed box (form factors from each patch sum to 1),
/// with eigenvalue exactly the albedo.
fn layer_ratios(r: &mut Report, t: &crate::tprf::Tprf, albedo: f64) {
    let mut worst: (f64, usize) = (0.0, 0);
    for k in 2..=BOX_LAYERS {
        let (prev, this) = (t.layer_sum(k - 1), t.layer_sum(k));
        let ratio = this / prev;
        if ratio / albedo > worst.0 {
            worst = (ratio / albedo, k);
        }
        r.check(this <= prev * albedo * LAYER_SLACK, || {
            format!(
                "bounce {k} ({this:.6e}) exceeds {albedo} x {LAYER_SLACK} x bounce {} ({prev:.6e})",
                k - 1
            )
        });
    }
    let last = t.layer_sum(BOX_LAYERS) / t.layer_sum(BOX_LAYERS - 1);
    // Measured |ratio - albedo| at bounce 16: below 1e-7 for both boxes.
    r.check((last - albedo).abs() < 1e-5, || {
        format!(
            "bounce {BOX_LAYERS} / bounce {} = {last:.6}, not the albedo {albedo}",
            BOX_LAYERS - 1
        )
    });
    r.figure(format!(
        "max bounce ratio {:.3} x {albedo} (k = {}), bounce {BOX_LAYERS}/{} - {albedo} = {:+.1e}",
        worst.0,
        worst.1,
        BOX_LAYERS - 1,
        last - albedo
    ));
}

/// Bounces the cells method computed, read from its note ("... N bounces computed ...") for the
/// figures only.
fn bounces_computed(t: &crate::tprf::Tprf) -> Option<usize> {
    let note = &t.left_out.note;
    let end = note.find(" bounces computed")?;
    note[..end]
        .rsplit(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

/// Albedo 0.99, window 0-1000 m in 1 m bins: the tolerance (1%) stops the iteration after about
/// 580 bounces (770 m of path), well inside the window, so it must end by its own criterion.
fn white_box_099(r: &mut Report) -> Result<(), String> {
    let albedo = 0.99;
    let tolerance = 1e-2;
    let box_scene = scene("white-box-0.99", &white_box(albedo, 1.0, 1000))?;
    let t = cells(&box_scene, 1.0, 32, tolerance, BOX_LAYERS)?;
    r.sane("cells", &t);
    let total = t.total_sum();
    let bound = t.left_out.energy_bound;
    let bounces = bounces_computed(&t);
    r.figure(format!(
        "cells: {} bounces, total {total:.4}, bound {}",
        bounces.map_or("?".to_string(), |b| b.to_string()),
        bound.map_or("none".to_string(), |b| format!(
            "{b:.3e} ({:.2}% of total)",
            100.0 * b / total
        ))
    ));
    match bound {
        Some(b) => {
            // A zero bound means the window ran out first: the window was too short for the case.
            r.check(b > 0.0, || {
                "the iteration ended at the window's end, not by its tolerance".to_string()
            });
            r.check(b <= tolerance * total * (1.0 + 1e-9), || {
                format!("bound {b:e} above the tolerance {tolerance} x total {total:e}")
            });
        }
        None => {
            r.check(false, || {
                format!("no bound on the remaining bounces: {}", t.left_out.note)
            });
        }
    }
    // An iteration stopped by its cap of 100 000 bounces instead would fail the bound check above.
    layer_ratios(r, &t, albedo);
    // Bounce 1 ends before 2 x the box diagonal (6.93 m): a 10 m window holds all of it, and keeps
    // the path tracer's paths short.
    let short = scene("white-box-0.99-short", &white_box(albedo, 1.0, 10))?;
    let mc = path(&short, 1 << 18, 99, 2)?;
    r.sane("path", &mc);
    let z = z_score(t.layer_sum(1), mc.layer_sum(1), layer_sum_variance(&mc, 1));
    r.figure(format!(
        "bounce 1: cells {:.6} path {:.6} (z = {z:.2})",
        t.layer_sum(1),
        mc.layer_sum(1)
    ));
    r.check(z.abs() < 4.5, || {
        format!("bounce 1 differs by {z:.2} sigma")
    });
    Ok(())
}

/// Albedo 0.999, window 0-200 m in 1 m bins. An early stop (tolerance 10%) is compared with a
/// run to the end of the window (tolerance 0: the iteration ends when no radiosity is left that
/// could reach the eye before the window closes, so that run leaves nothing in the window out).
fn white_box_0999(r: &mut Report) -> Result<(), String> {
    let albedo = 0.999;
    let box_scene = scene("white-box-0.999", &white_box(albedo, 1.0, 200))?;
    let early = cells(&box_scene, 1.0, 32, 0.1, BOX_LAYERS)?;
    let late = cells(&box_scene, 1.0, 32, 0.0, BOX_LAYERS)?;
    r.sane("early run", &early);
    r.sane("run to the window's end", &late);
    let count =
        |t: &crate::tprf::Tprf| bounces_computed(t).map_or("?".to_string(), |b| b.to_string());
    let Some(bound) = early.left_out.energy_bound else {
        r.check(false, || {
            format!("the early run has no bound: {}", early.left_out.note)
        });
        return Ok(());
    };
    r.check(late.left_out.energy_bound == Some(0.0), || {
        format!(
            "the run to the window's end left something out: {}",
            late.left_out.note
        )
    });
    let missing = late.total_sum() - early.total_sum();
    r.figure(format!(
        "early stop after {} bounces: missing {missing:.3e} <= bound {bound:.3e}; window exhausted after {} bounces, total {:.5}",
        count(&early),
        count(&late),
        late.total_sum()
    ));
    r.check(missing >= 0.0, || {
        format!("stopping early added energy ({missing:e})")
    });
    r.check(missing <= bound, || {
        format!("left out {missing:e}, more than the bound {bound:e}")
    });
    r.check(bound > 0.0, || {
        "the early run was not early: the window ran out first".to_string()
    });
    layer_ratios(r, &late, albedo);
    Ok(())
}
