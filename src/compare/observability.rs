//! Which combinations of geometry parameters a sweep can tell apart from the sensor unit's own
//! timing parameters: before a mounting is fitted, each direction in parameter space is asked
//! how much of its effect on the returns' arrival times survives once the unit's offsets, time
//! scales and bin width have absorbed all they can. A direction whose effect they absorb (a
//! sensor moved along the optical axis over a plane shifts every zone by a constant, which the
//! zone offsets take) or that has no effect at all (a sensor slid along the plane) is held at its
//! start and reported, never fitted: fitting it would only trade it against the unit.
//!
//! The arrivals are linearised: row i (a channel of a record) moves by sum_k J_ik p_k for
//! geometry parameters p and sum_l U_il q_l for unit parameters q, rows weighted by w_i (their
//! timing information, e.g. their counts). With P the w-weighted projection onto U's columns,
//! a direction d retains mu(d) = |(I - P) J d|^2_w / |J d|^2_w of its effect; the directions are
//! the generalised eigenvectors of (J^T W (I - P) J, J^T W J), mu their eigenvalues in [0, 1].

use super::eigen::symmetric_eigen;

/// A direction keeps at least this share of its squared effect to be fitted: 1% of its
/// amplitude left over once the unit has absorbed what it can.
pub const MIN_RETAINED: f64 = 1e-4;

/// Per unit of a parameter, a direction moving every row by less than this RMS path (metres)
/// has no effect: a micrometre per millimetre or milliradian, where finite-difference rounding
/// of ray-cast paths lives. The part of a direction's effect the unit cannot absorb must reach
/// it too for the direction to be fitted (a direction 99.5% absorbed whose rest moves returns
/// by 0.3 um per mm would be fitted to noise and model misfit, metres away).
pub const NO_EFFECT_RMS_M: f64 = 1e-6;

/// A direction in geometry-parameter space (unit length) and the share of its effect the unit
/// cannot absorb (0 when it has no effect at all).
#[derive(Debug, Clone, PartialEq)]
pub struct Direction {
    pub vector: Vec<f64>,
    pub retained: f64,
    /// RMS over the rows of the path it moves per unit (metres), before the unit absorbs any.
    pub rms_effect_m: f64,
}

/// The geometry directions a sweep can fit and those it cannot.
#[derive(Debug, Clone, PartialEq)]
pub struct Observability {
    pub fitted: Vec<Direction>,
    pub held: Vec<Direction>,
}

/// Split geometry-parameter space into fitted and held directions. `geometry[k]` and `unit[l]`
/// are columns over the rows (metres of path per unit), `weights` the rows' weights.
pub fn analyse(geometry: &[Vec<f64>], unit: &[Vec<f64>], weights: &[f64]) -> Observability {
    let k = geometry.len();
    let rows = weights.len();
    let dot = |a: &[f64], b: &[f64]| -> f64 {
        a.iter()
            .zip(b)
            .zip(weights)
            .map(|((x, y), w)| x * y * w)
            .sum()
    };
    // A w-orthonormal basis of the unit's columns (columns it repeats are dropped).
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for column in unit {
        let norm0 = dot(column, column).sqrt();
        if !(norm0 > 0.0) {
            continue;
        }
        let mut q = column.clone();
        for b in &basis {
            let c = dot(&q, b);
            q.iter_mut().zip(b).for_each(|(x, y)| *x -= c * y);
        }
        let norm = dot(&q, &q).sqrt();
        if norm > 1e-9 * norm0 {
            q.iter_mut().for_each(|x| *x /= norm);
            basis.push(q);
        }
    }
    let projected: Vec<Vec<f64>> = geometry
        .iter()
        .map(|column| {
            let mut r = column.clone();
            for b in &basis {
                let c = dot(&r, b);
                r.iter_mut().zip(b).for_each(|(x, y)| *x -= c * y);
            }
            r
        })
        .collect();
    let gram = |a: &[Vec<f64>]| -> Vec<Vec<f64>> {
        (0..k)
            .map(|i| (0..k).map(|j| dot(&a[i], &a[j])).collect())
            .collect()
    };
    let total_weight: f64 = weights.iter().sum::<f64>().max(1e-300);
    let (values, vectors) = symmetric_eigen(gram(geometry));
    let mut held = Vec::new();
    // Directions with an effect, scaled to unit effect (the whitened basis).
    let mut whitened: Vec<Vec<f64>> = Vec::new();
    for (e, &lambda) in values.iter().enumerate() {
        let v: Vec<f64> = (0..k).map(|i| vectors[i][e]).collect();
        let rms = (lambda.max(0.0) / total_weight).sqrt();
        if rms < NO_EFFECT_RMS_M || rows == 0 {
            held.push(Direction {
                vector: v,
                retained: 0.0,
                rms_effect_m: rms,
            });
        } else {
            whitened.push(v.iter().map(|x| x / lambda.sqrt()).collect());
        }
    }
    let m = whitened.len();
    let gp = gram(&projected);
    let reduced: Vec<Vec<f64>> = (0..m)
        .map(|a| {
            (0..m)
                .map(|b| {
                    (0..k)
                        .map(|i| {
                            (0..k)
                                .map(|j| whitened[a][i] * gp[i][j] * whitened[b][j])
                                .sum::<f64>()
                        })
                        .sum()
                })
                .collect()
        })
        .collect();
    let (mus, es) = symmetric_eigen(reduced);
    let mut fitted = Vec::new();
    for (e, &mu) in mus.iter().enumerate() {
        let mut d: Vec<f64> = (0..k)
            .map(|i| (0..m).map(|a| whitened[a][i] * es[a][e]).sum())
            .collect();
        let norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        d.iter_mut().for_each(|x| *x /= norm);
        // A unit step along d: its raw effect.
        let effect: f64 = (0..k)
            .map(|i| {
                (0..k)
                    .map(|j| d[i] * d[j] * dot(&geometry[i], &geometry[j]))
                    .sum::<f64>()
            })
            .sum();
        let direction = Direction {
            vector: d,
            retained: mu.clamp(0.0, 1.0),
            rms_effect_m: (effect.max(0.0) / total_weight).sqrt(),
        };
        // Fitted when enough of its effect is its own and that part itself moves the returns.
        let own_rms = direction.rms_effect_m * direction.retained.sqrt();
        if mu >= MIN_RETAINED && own_rms >= NO_EFFECT_RMS_M {
            fitted.push(direction);
        } else {
            held.push(direction);
        }
    }
    fitted.sort_by(|a, b| b.retained.total_cmp(&a.retained));
    Observability { fitted, held }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three channels over five records; the unit has a constant offset per channel. A column
    /// that is one constant everywhere is absorbed entirely; one that grows with the record r
    /// is the constant 2 (r's mean) plus a part no offset can take, so the direction that
    /// survives whole is the trend minus twice the constant, (-2, 1) / sqrt 5, with all of its
    /// effect retained; a zero column has no effect.
    #[test]
    fn constants_are_absorbed_by_offsets_and_trends_survive() {
        let (records, channels) = (5usize, 3usize);
        let rows = records * channels;
        let row = |r: usize, c: usize| r * channels + c;
        let mut offsets = vec![vec![0.0; rows]; channels];
        let mut constant = vec![0.0; rows];
        let mut trend = vec![0.0; rows];
        for r in 0..records {
            for c in 0..channels {
                offsets[c][row(r, c)] = 1e-3;
                constant[row(r, c)] = 1e-3;
                trend[row(r, c)] = 1e-3 * r as f64;
            }
        }
        let zero = vec![0.0; rows];
        let weights = vec![1.0; rows];
        let o = analyse(&[constant, trend, zero], &offsets, &weights);
        assert_eq!(o.fitted.len(), 1, "{o:?}");
        let d = &o.fitted[0].vector;
        let sign = d[1].signum();
        let want = [-2.0 / 5f64.sqrt(), 1.0 / 5f64.sqrt(), 0.0];
        for (got, want) in d.iter().zip(want) {
            assert!((sign * got - want).abs() < 1e-9, "{d:?}");
        }
        assert!((o.fitted[0].retained - 1.0).abs() < 1e-9, "{o:?}");
        assert_eq!(o.held.len(), 2);
        let absorbed = o.held.iter().find(|h| h.rms_effect_m > 0.0).unwrap();
        assert!(absorbed.retained < 1e-12, "{absorbed:?}");
        assert!(absorbed.vector[0].abs() > 0.0);
        assert!(o.held.iter().any(|h| h.rms_effect_m == 0.0));
    }
}
