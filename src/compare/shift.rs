//! Sub-bin time shifts of a binned curve that keep its area.
//!
//! The simulation is given on fine bins (`per_bin` of them to each measured bin), each value the
//! integral of the signal over its fine bin, so the curve is represented by its cumulative
//! integral F at the fine edges. Between edges F is a cubic Hermite interpolant whose slopes are
//! the density estimated from the neighbouring fine bins, so the shifted curve is smooth in the
//! shift (the likelihood can be differentiated) and exact at shifts of whole fine bins. Measured
//! bin i of the curve delayed by s measured bins is F((i + 1 - s) k) - F((i - s) k) with k =
//! `per_bin`; before the first edge F is 0 and after the last it is the total, so energy moved
//! out of the window is lost, as in a real record. A pulse a couple of bins wide needs fine bins:
//! read at the measured bins alone, its sub-bin position is not in the data (16 per bin keeps
//! the interpolation's offset error below 1e-3 bins on the tests' 2-bin pulse).

/// A binned curve ready to be read at any shift.
#[derive(Debug, Clone)]
pub struct ShiftableCurve {
    /// Cumulative integral at edges 0..=n.
    cumulative: Vec<f64>,
    /// Density (value per fine bin width) at edges 0..=n, the Hermite slopes.
    density: Vec<f64>,
    /// Fine bins per measured bin.
    per_bin: usize,
}

impl ShiftableCurve {
    /// A curve on fine bins, `per_bin` to each measured bin (`bins.len()` must be a multiple of
    /// it; any remainder is dropped).
    pub fn new(bins: &[f64], per_bin: usize) -> Self {
        let per_bin = per_bin.max(1);
        let bins = &bins[..bins.len() - bins.len() % per_bin];
        let n = bins.len();
        let mut cumulative = Vec::with_capacity(n + 1);
        let mut sum = 0.0;
        cumulative.push(0.0);
        for v in bins {
            sum += v;
            cumulative.push(sum);
        }
        // At an interior edge the density is the mean of the two bins it separates; outside the
        // window the signal is taken as zero, so the outer edges see half their one bin.
        let density = (0..=n)
            .map(|k| {
                let left = if k > 0 { bins[k - 1] } else { 0.0 };
                let right = if k < n { bins[k] } else { 0.0 };
                0.5 * (left + right)
            })
            .collect();
        ShiftableCurve {
            cumulative,
            density,
            per_bin,
        }
    }

    /// Measured bins.
    pub fn len(&self) -> usize {
        self.fine_len() / self.per_bin
    }

    fn fine_len(&self) -> usize {
        self.cumulative.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// F(x) and F'(x) at a position x in fine bins from the first edge.
    fn at(&self, x: f64) -> (f64, f64) {
        let n = self.fine_len();
        if x <= 0.0 {
            return (0.0, 0.0);
        }
        if x >= n as f64 {
            return (self.cumulative[n], 0.0);
        }
        let k = (x.floor() as usize).min(n - 1);
        let u = x - k as f64;
        let (f0, f1) = (self.cumulative[k], self.cumulative[k + 1]);
        let (d0, d1) = (self.density[k], self.density[k + 1]);
        // Cubic Hermite basis on [0, 1].
        let u2 = u * u;
        let u3 = u2 * u;
        let value = (2.0 * u3 - 3.0 * u2 + 1.0) * f0
            + (u3 - 2.0 * u2 + u) * d0
            + (-2.0 * u3 + 3.0 * u2) * f1
            + (u3 - u2) * d1;
        let slope = (6.0 * u2 - 6.0 * u) * f0
            + (3.0 * u2 - 4.0 * u + 1.0) * d0
            + (-6.0 * u2 + 6.0 * u) * f1
            + (3.0 * u2 - 2.0 * u) * d1;
        (value, slope)
    }

    /// The curve delayed by `shift_bins` (positive: later), and the derivative of each bin with
    /// respect to the shift, written into `values` and `derivatives` (each of the curve's length).
    pub fn shifted(&self, shift_bins: f64, values: &mut [f64], derivatives: &mut [f64]) {
        let k = self.per_bin as f64;
        let (mut f_lo, mut d_lo) = self.at(-shift_bins * k);
        for i in 0..self.len() {
            let (f_hi, d_hi) = self.at((i as f64 + 1.0 - shift_bins) * k);
            values[i] = f_hi - f_lo;
            // d/ds [F((i + 1 - s) k) - F((i - s) k)] = k (F'((i - s) k) - F'((i + 1 - s) k))
            derivatives[i] = k * (d_lo - d_hi);
            (f_lo, d_lo) = (f_hi, d_hi);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gaussian(n: usize, centre: f64, sigma: f64) -> Vec<f64> {
        // Exact bin integrals of a Gaussian density via erf differences would need erf; a fine
        // midpoint sum per bin is accurate to ~1e-9 here.
        (0..n)
            .map(|i| {
                (0..1000)
                    .map(|k| {
                        let t = i as f64 + (k as f64 + 0.5) / 1000.0;
                        (-(t - centre).powi(2) / (2.0 * sigma * sigma)).exp() / 1000.0
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn whole_bin_shifts_move_the_bins_exactly() {
        let bins = gaussian(40, 15.3, 2.0);
        let curve = ShiftableCurve::new(&bins, 1);
        let (mut v, mut d) = (vec![0.0; 40], vec![0.0; 40]);
        curve.shifted(3.0, &mut v, &mut d);
        for i in 3..40 {
            assert!((v[i] - bins[i - 3]).abs() < 1e-12, "bin {i}");
        }
        curve.shifted(0.0, &mut v, &mut d);
        assert!(v.iter().zip(&bins).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn a_sub_bin_shift_keeps_the_area_and_follows_the_signal() {
        let bins = gaussian(60, 25.0, 3.0);
        let moved = gaussian(60, 25.37, 3.0);
        let curve = ShiftableCurve::new(&bins, 1);
        let (mut v, mut d) = (vec![0.0; 60], vec![0.0; 60]);
        curve.shifted(0.37, &mut v, &mut d);
        let area: f64 = v.iter().sum();
        assert!((area - bins.iter().sum::<f64>()).abs() < 1e-12);
        let peak = moved.iter().cloned().fold(0.0, f64::max);
        let worst = v
            .iter()
            .zip(&moved)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // A smooth 3-bin Gaussian is interpolated to a small fraction of its peak.
        assert!(worst < 2e-3 * peak, "worst {worst} of peak {peak}");
    }

    #[test]
    fn the_derivative_matches_a_finite_difference() {
        let bins = gaussian(50, 20.0, 1.5);
        let curve = ShiftableCurve::new(&bins, 1);
        let (mut v, mut d) = (vec![0.0; 50], vec![0.0; 50]);
        let (mut vp, mut vm, mut dd) = (vec![0.0; 50], vec![0.0; 50], vec![0.0; 50]);
        for s in [-1.3, -0.2, 0.45, 2.71] {
            let h = 1e-6;
            curve.shifted(s, &mut v, &mut d);
            curve.shifted(s + h, &mut vp, &mut dd);
            curve.shifted(s - h, &mut vm, &mut dd);
            for i in 0..50 {
                let fd = (vp[i] - vm[i]) / (2.0 * h);
                assert!(
                    (fd - d[i]).abs() < 1e-6,
                    "shift {s} bin {i}: {fd} vs {}",
                    d[i]
                );
            }
        }
    }
}
