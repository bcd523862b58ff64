//! Error of a render against a reference: relative L1 and L2 over every pixel and bin, per bounce.

use super::Reference;
use crate::tprf::Tprf;

/// Bounce layers whose error is reported separately: 1..=REPORTED_BOUNCES.
pub const REPORTED_BOUNCES: usize = 4;

/// How far one render is from the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorFigures {
    /// sum |x - ref| / sum |ref| over all pixels and bins of the total.
    pub rel_l1: f64,
    /// sqrt(sum (x - ref)^2 / sum ref^2) over all pixels and bins of the total.
    pub rel_l2: f64,
    /// Relative L1 error of bounce k (index k - 1), `None` when the reference or the render does
    /// not have that layer, or the reference's layer is empty (the ratio is undefined).
    pub bounce_rel_l1: [Option<f64>; REPORTED_BOUNCES],
}

/// sum |x - r| / sum |r|; not finite when the reference is all zero.
pub fn relative_l1(x: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(x.len(), reference.len(), "compared arrays differ in length");
    let (diff, mass) = x
        .iter()
        .zip(reference)
        .fold((0.0, 0.0), |(d, m), (&x, &r)| {
            (d + (x - r).abs(), m + r.abs())
        });
    diff / mass
}

/// sqrt(sum (x - r)^2 / sum r^2); not finite when the reference is all zero.
pub fn relative_l2(x: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(x.len(), reference.len(), "compared arrays differ in length");
    let (diff, mass) = x
        .iter()
        .zip(reference)
        .fold((0.0, 0.0), |(d, m), (&x, &r)| {
            (d + (x - r) * (x - r), m + r * r)
        });
    (diff / mass).sqrt()
}

/// Error figures of `run` against `reference`, which must have the run's shape.
pub fn measure(run: &Tprf, reference: &Reference) -> ErrorFigures {
    let mut bounce_rel_l1 = [None; REPORTED_BOUNCES];
    for (k, slot) in (1..=REPORTED_BOUNCES).zip(bounce_rel_l1.iter_mut()) {
        if k > run.max_bounce {
            continue;
        }
        if let Some(Some(r)) = reference.layers.get(k) {
            if r.iter().any(|&v| v != 0.0) {
                *slot = Some(relative_l1(&run.layers[k], r));
            }
        }
    }
    ErrorFigures {
        rel_l1: relative_l1(&run.total, &reference.total),
        rel_l2: relative_l2(&run.total, &reference.total),
        bounce_rel_l1,
    }
}

/// Error figures of the whole image's response: `run`'s pixels summed bin by bin, against a
/// reference already summed the same way ([`Reference::summed_over_pixels`]).
pub fn measure_image_sum(run: &Tprf, summed_reference: &Reference) -> ErrorFigures {
    let bins = run.axis.count;
    let sum = |v: &[f64]| super::reference::sum_over_pixels(v, bins);
    let mut bounce_rel_l1 = [None; REPORTED_BOUNCES];
    for (k, slot) in (1..=REPORTED_BOUNCES).zip(bounce_rel_l1.iter_mut()) {
        if k > run.max_bounce {
            continue;
        }
        if let Some(Some(r)) = summed_reference.layers.get(k) {
            if r.iter().any(|&v| v != 0.0) {
                *slot = Some(relative_l1(&sum(&run.layers[k]), r));
            }
        }
    }
    let total = sum(&run.total);
    ErrorFigures {
        rel_l1: relative_l1(&total, &summed_reference.total),
        rel_l2: relative_l2(&total, &summed_reference.total),
        bounce_rel_l1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_errors_of_a_known_difference() {
        let r = [1.0, 2.0, 0.0, 1.0];
        let x = [1.5, 2.0, 0.5, 1.0];
        assert!((relative_l1(&x, &r) - 1.0 / 4.0).abs() < 1e-15);
        assert!((relative_l2(&x, &r) - (0.5f64 / 6.0).sqrt()).abs() < 1e-15);
        assert_eq!(relative_l1(&r, &r), 0.0);
        assert!(!relative_l1(&x, &[0.0; 4]).is_finite());
    }
}
