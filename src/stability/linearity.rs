//! Linearity across magnitudes: light energies from 1e-15 J to 1e6 J must scale the result
//! exactly (same seed), and an albedo of 1e-6 must put bounce 3 twelve orders of magnitude below
//! bounce 1 without losing it to rounding: scattering is linear in the albedo.

use super::surfaces::corner_text;
use super::{Case, Report, cells, path, scene};
use crate::tprf::Tprf;

pub(super) fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "energies-1e-15-to-1e6",
            invariant: "the corner at 1e-15, 1 and 1e6 J (same seed; path and cells): every bin of every layer scales by the energy ratio within 1e-12 relative, none underflows to zero",
            run: energies,
        },
        Case {
            name: "bounce-12-orders-down",
            invariant: "the corner at albedo 1e-6 against 0.8 (cells and path): (b2/b1) and (b3/b1) scale as (1e-6/0.8) and (1e-6/0.8)^2 to 1e-9 relative, b3 positive, finite and 12 orders below b1",
            run: tiny_albedo,
        },
    ]
}

/// Largest relative deviation of `scaled` from `factor x base` over every layer and the total
/// (and, with `variance`, of the variances from factor^2 x base's), and how many bins are zero
/// in one and not the other.
/// The worst relative deviation from exact scaling of the values, of the standard errors (when
/// `errors`), and how many bins are zero in one result and not the other.
fn scaling(base: &Tprf, scaled: &Tprf, factor: f64, errors: bool) -> (f64, f64, usize) {
    let mut mismatched = 0;
    let mut compare = |pairs: &mut dyn Iterator<Item = (f64, f64)>| {
        let mut worst = 0.0f64;
        for (x, y) in pairs {
            if (x == 0.0) != (y == 0.0) {
                mismatched += 1;
            } else if x != 0.0 {
                worst = worst.max(((y / factor) / x - 1.0).abs());
            }
        }
        worst
    };
    let mut value_dev = 0.0f64;
    for (a, b) in base.layers.iter().zip(&scaled.layers) {
        value_dev = value_dev.max(compare(&mut a.iter().copied().zip(b.iter().copied())));
    }
    value_dev = value_dev.max(compare(
        &mut base.total.iter().copied().zip(scaled.total.iter().copied()),
    ));
    let mut error_dev = 0.0f64;
    if errors {
        for (a, b) in base.layer_error.iter().zip(&scaled.layer_error) {
            let pairs = a.iter().zip(b).map(|(&x, &y)| (f64::from(x), f64::from(y)));
            error_dev = error_dev.max(compare(&mut pairs.into_iter()));
        }
    }
    (value_dev, error_dev, mismatched)
}

fn energies(r: &mut Report) -> Result<(), String> {
    let at = |e: f64| {
        scene(
            "energies",
            &corner_text(0.8, &format!(r#""energy_j": {e:e}"#)),
        )
    };
    let scenes = [at(1.0)?, at(1e-15)?, at(1e6)?];
    for method in ["path", "cells"] {
        let render = |s| match method {
            "path" => path(s, 1 << 16, 71, 4),
            _ => cells(s, 0.25, 16, 1e-6, 4),
        };
        let base = render(&scenes[0])?;
        r.sane(&format!("{method} at 1 J"), &base);
        let nonzero = base.layers.iter().flatten().filter(|&&v| v != 0.0).count();
        r.check(nonzero > 0, || format!("{method}: the 1 J render is empty"));
        let mut worst = 0.0f64;
        for (s, factor) in scenes[1..].iter().zip([1e-15, 1e6]) {
            let t = render(s)?;
            r.sane(&format!("{method} at {factor:e} J"), &t);
            // The standard errors scale too; they are stored in f32 (rounded up), so they follow
            // to f32's rounding: a relative 2^-23 each way.
            let (dev, error_dev, mismatched) = scaling(&base, &t, factor, method == "path");
            worst = worst.max(dev);
            r.check(error_dev < 4.0 * f64::from(f32::EPSILON), || {
                format!("{method} at {factor:e} J: a standard error deviates {error_dev:.2e} from exact scaling")
            });
            r.check(mismatched == 0, || {
                format!("{method} at {factor:e} J: {mismatched} bins zero at one energy and not the other")
            });
            r.check(dev < 1e-12, || {
                format!("{method} at {factor:e} J: a bin deviates {dev:.2e} from exact scaling")
            });
        }
        r.figure(format!(
            "{method}: {nonzero} nonzero bins, worst deviation {worst:.1e}"
        ));
    }
    Ok(())
}

/// Bounce k carries albedo^k in a scene of one material: ratios of layers between two albedos are
/// powers of the albedo ratio, exactly up to rounding. The path tracer's first three bounces come
/// before any Russian roulette, so with one seed they follow the same paths at both albedos.
fn tiny_albedo(r: &mut Report) -> Result<(), String> {
    let light = r#""intensity_j_per_sr": 1.0"#;
    let (low, high) = (1e-6, 0.8);
    let dark = scene("bounce-12-orders-down", &corner_text(low, light))?;
    let white = scene("bounce-12-orders-down-reference", &corner_text(high, light))?;
    for method in ["cells", "path"] {
        // Tolerance 1e-30: at albedo 1e-6 the bound must stay above it until bounce 3
        // is computed (it falls by about 1e-6 per bounce).
        let render = |s| match method {
            "cells" => cells(s, 0.25, 16, 1e-30, 4),
            _ => path(s, 1 << 16, 81, 4),
        };
        let (a, b) = (render(&dark)?, render(&white)?);
        r.sane(&format!("{method} at albedo {low:e}"), &a);
        r.sane(&format!("{method} at albedo {high}"), &b);
        let (a1, a2, a3) = (a.layer_sum(1), a.layer_sum(2), a.layer_sum(3));
        let (b1, b2, b3) = (b.layer_sum(1), b.layer_sum(2), b.layer_sum(3));
        let q = low / high;
        let dev2 = (a2 / a1) / (b2 / b1) / q - 1.0;
        let dev3 = (a3 / a1) / (b3 / b1) / (q * q) - 1.0;
        r.check(a3 > 0.0 && a3.is_finite() && a2 > 0.0, || {
            format!("{method}: bounce 2 {a2:e}, bounce 3 {a3:e} at albedo {low:e}")
        });
        r.check(a3 / a1 < 1e-11, || {
            format!(
                "{method}: bounce 3 / bounce 1 = {:e}, not 12 orders down",
                a3 / a1
            )
        });
        r.check(dev2.abs() < 1e-9, || {
            format!("{method}: bounce 2 ratio off by {dev2:e}")
        });
        r.check(dev3.abs() < 1e-9, || {
            format!("{method}: bounce 3 ratio off by {dev3:e}")
        });
        r.figure(format!(
            "{method}: b2/b1 = {:.3e}, b3/b1 = {:.3e}, deviations {dev2:.0e}, {dev3:.0e}",
            a2 / a1,
            a3 / a1
        ));
    }
    Ok(())
}
