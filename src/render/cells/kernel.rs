//! Delays on the time grid: how a histogram bin's energy lands in later bins after a transfer
//! whose delay is spread over a range (the extent of the patches), computed exactly.
//!
//! A bin's energy is taken as spread uniformly over the bin (the histogram is piecewise
//! constant); a transfer adds a delay uniform on [d - W/2, d + W/2], with W the width whose
//! variance matches the spread of distances between the two patches. The arrival is the sum of
//! the two uniforms, a trapezoid, and its mass in each target bin comes from its exact CDF,
//! so weights sum to 1 and energy is conserved to rounding.

/// Weights of a delay kernel on a grid of bin width `w`: bin `n`'s energy goes to bins
/// `n + offset + q` with weight `weights[q]`.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayKernel {
    pub offset: i64,
    pub weights: Vec<f64>,
}

impl DelayKernel {
    /// Kernel for mean delay `delay` (same units as `w`) and spread width `spread` (>= 0), on a
    /// grid of `bins` bins: shifts of `bins` or more can land nowhere and are not stored.
    pub fn new(delay: f64, spread: f64, w: f64, bins: usize) -> Self {
        // Arrival relative to the source bin's start: U[0, w) + U[delay - spread/2, delay + spread/2).
        let lo = snap_to_edge(delay - 0.5 * spread, w);
        let hi = snap_to_edge(delay + w + 0.5 * spread, w);
        let (first, last) = clip(
            (lo / w).floor() as i64,
            (hi / w).ceil() as i64 - 1,
            -(bins as i64),
            bins as i64,
        );
        let cdf = |x: f64| sum_of_uniforms_cdf(x - lo, w, spread);
        let mut weights = bin_masses(first, last, w, cdf);
        normalise(&mut weights, clipped(lo, hi, first, last, w));
        DelayKernel {
            offset: first,
            weights,
        }
    }
}

impl DelayKernel {
    /// Kernel for an impulse (not a bin) arriving at `arrival` after the grid origin, spread
    /// uniformly over a width `spread` (>= 0): the mass of [arrival - spread/2, arrival + spread/2)
    /// in each bin `offset + q`.
    pub fn for_impulse(arrival: f64, spread: f64, w: f64, bins: usize) -> Self {
        if spread <= 1e-12 * w {
            return DelayKernel {
                offset: (arrival / w).floor() as i64,
                weights: vec![1.0],
            };
        }
        let lo = snap_to_edge(arrival - 0.5 * spread, w);
        let hi = snap_to_edge(arrival + 0.5 * spread, w);
        let (first, last) = clip(
            (lo / w).floor() as i64,
            (hi / w).ceil() as i64 - 1,
            0,
            bins as i64,
        );
        let mut weights: Vec<f64> = (first..=last)
            .map(|m| (((m + 1) as f64 * w).min(hi) - (m as f64 * w).max(lo)).max(0.0) / spread)
            .collect();
        normalise(&mut weights, clipped(lo, hi, first, last, w));
        DelayKernel {
            offset: first,
            weights,
        }
    }

    /// Kernel for an impulse arriving at `arrival` plus a delay that varies linearly over a cell,
    /// by `a` along one edge and `b` along the other: the sum of two uniforms of widths |a| and
    /// |b|, a trapezoid, put on the bins through its exact CDF.
    pub fn for_cell(arrival: f64, a: f64, b: f64, w: f64, bins: usize) -> Self {
        let mut weights = Vec::new();
        let offset = Self::cell_weights_into(arrival, a, b, w, bins, &mut weights);
        DelayKernel { offset, weights }
    }

    /// The weights `for_cell` gives, written into `weights` (cleared first, so a caller that
    /// builds millions of kernels can reuse one buffer), and their offset.
    pub fn cell_weights_into(
        arrival: f64,
        a: f64,
        b: f64,
        w: f64,
        bins: usize,
        weights: &mut Vec<f64>,
    ) -> i64 {
        weights.clear();
        let (a, b) = (a.abs(), b.abs());
        if a + b <= 1e-12 * w {
            weights.push(1.0);
            return (arrival / w).floor() as i64;
        }
        let lo = snap_to_edge(arrival - 0.5 * (a + b), w);
        let hi = snap_to_edge(arrival + 0.5 * (a + b), w);
        let (first, last) = clip(
            (lo / w).floor() as i64,
            (hi / w).ceil() as i64 - 1,
            0,
            bins as i64,
        );
        if first == last && !clipped(lo, hi, first, last, w) {
            // Inside one bin: all of it lands there.
            weights.push(1.0);
            return first;
        }
        let (wide, narrow) = if a >= b { (a, b) } else { (b, a) };
        let cdf = |x: f64| sum_of_uniforms_cdf(x - lo, wide, narrow);
        let mut below = cdf(first as f64 * w);
        for m in first..=last {
            let above = cdf((m + 1) as f64 * w);
            weights.push((above - below).max(0.0));
            below = above;
        }
        normalise(weights, clipped(lo, hi, first, last, w));
        first
    }

    /// Add `scale x source[n]` to `target[n + offset + q] x weights[q]` for `n` in `active`,
    /// dropping what falls outside `target`.
    #[inline]
    pub fn apply(
        &self,
        source: &[f64],
        active: std::ops::Range<usize>,
        scale: f64,
        target: &mut [f64],
    ) {
        let len = target.len() as i64;
        for (q, &wq) in self.weights.iter().enumerate() {
            let shift = self.offset + q as i64;
            let k = scale * wq;
            // n + shift must lie in [0, len).
            let n_lo = (active.start as i64).max(-shift).max(0) as usize;
            let n_hi = (active.end as i64).min(len - shift).max(0) as usize;
            if n_lo >= n_hi {
                continue;
            }
            // Slices of equal length, so the loop has no bounds checks and vectorises: this is
            // the inner loop of every transfer and gather.
            let from = &source[n_lo..n_hi];
            let to_start = (n_lo as i64 + shift) as usize;
            let to = &mut target[to_start..to_start + from.len()];
            for (t, s) in to.iter_mut().zip(from) {
                *t += k * s;
            }
        }
    }
}

/// Mass of each bin `first..=last` (width `w`) under a distribution given by its CDF.
fn bin_masses(first: i64, last: i64, w: f64, cdf: impl Fn(f64) -> f64) -> Vec<f64> {
    let mut weights = Vec::with_capacity((last - first + 1).max(0) as usize);
    let mut below = cdf(first as f64 * w);
    for m in first..=last {
        let above = cdf((m + 1) as f64 * w);
        weights.push((above - below).max(0.0));
        below = above;
    }
    weights
}

/// The bin range [first, last] cut to [lo_bin, hi_bin): bins outside the grid receive nothing,
/// so a spread far wider than the grid does not allocate weights for them. An empty range comes
/// back as (lo_bin, lo_bin - 1).
fn clip(first: i64, last: i64, lo_bin: i64, hi_bin: i64) -> (i64, i64) {
    let last = last.max(first);
    let (a, b) = (first.max(lo_bin), last.min(hi_bin - 1));
    if a > b { (lo_bin, lo_bin - 1) } else { (a, b) }
}

/// An end of a kernel's support moved onto the nearest bin edge when it lies within EDGE_SNAP
/// bins of one. A support that starts or ends at an edge in exact arithmetic (the plane's first
/// arrival, 2h, at a bin edge) can come out an ulp past it, and would then put a sliver of 1e-16
/// of its mass in the next bin, where no light can be; the shift is far below the paths' own
/// rounding.
fn snap_to_edge(x: f64, w: f64) -> f64 {
    const EDGE_SNAP: f64 = 1e-9;
    let edge = (x / w).round();
    if (x / w - edge).abs() < EDGE_SNAP {
        edge * w
    } else {
        x
    }
}

/// Whether clipping cut off part of the support [lo, hi).
fn clipped(lo: f64, hi: f64, first: i64, last: i64, w: f64) -> bool {
    lo < first as f64 * w || hi > (last + 1) as f64 * w
}

/// Rounding in the CDF differences: renormalise so a transfer conserves energy exactly, unless
/// the kernel was clipped to the grid (then the mass outside is rightly gone: it lands outside
/// the window).
fn normalise(weights: &mut [f64], was_clipped: bool) {
    let total: f64 = weights.iter().sum();
    if !was_clipped && total > 0.0 {
        weights.iter_mut().for_each(|x| *x /= total);
    }
}

/// CDF at `x` of U[0, a) + U[0, b) (a + b > 0): a trapezoid on [0, a + b].
fn sum_of_uniforms_cdf(x: f64, a: f64, b: f64) -> f64 {
    let (small, large) = if a <= b { (a, b) } else { (b, a) };
    if x <= 0.0 {
        0.0
    } else if x >= small + large {
        1.0
    } else if small <= 1e-12 * large {
        // One uniform only.
        (x / large).min(1.0)
    } else if x <= small {
        x * x / (2.0 * small * large)
    } else if x <= large {
        (x - 0.5 * small) / large
    } else {
        let r = small + large - x;
        1.0 - r * r / (2.0 * small * large)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_support_within_rounding_of_a_bin_edge_puts_no_sliver_past_it() {
        // Supports [1.95 - 1e-15, 2.05 + 1e-15) m on 1 cm bins: in exact arithmetic bins 195 to
        // 204, each a tenth. Unsnapped, bins 194 and 205 would get slivers of about 1e-13.
        let w = 0.01;
        for k in [
            DelayKernel::for_impulse(2.0, 0.1 + 2e-15, w, 1000),
            DelayKernel::for_cell(2.0, 0.05 + 1e-15, 0.05 + 1e-15, w, 1000),
        ] {
            assert_eq!(k.offset, 195, "{k:?}");
            assert_eq!(k.weights.len(), 10, "{k:?}");
            assert!(k.weights.iter().all(|&x| x > 1e-3), "{k:?}");
            assert!((k.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        // Farther than rounding from an edge, the support is kept as it is.
        let k = DelayKernel::for_impulse(2.0, 0.1 + 2e-6, w, 1000);
        assert_eq!((k.offset, k.weights.len()), (194, 12));
    }

    #[test]
    fn kernels_wider_than_the_grid_keep_only_the_grid() {
        // A spread of 1e9 bins on a grid of 10: ten weights of 1e-9 each, nothing else stored.
        let k = DelayKernel::for_impulse(5.0, 1e9, 1.0, 10);
        assert_eq!(k.offset, 0);
        assert_eq!(k.weights.len(), 10);
        assert!(k.weights.iter().all(|&x| (x - 1e-9).abs() < 1e-18));
        let k = DelayKernel::for_cell(-50.0, 1.0, 1.0, 1.0, 10);
        assert!(k.weights.is_empty());
        let k = DelayKernel::new(0.0, 1e9, 1.0, 10);
        assert_eq!((k.offset, k.weights.len()), (-10, 20));
    }

    #[test]
    fn a_cell_kernel_is_the_trapezoid_of_its_two_edges() {
        // Widths 1 and 1 centred on 2.0: a triangle on [1, 3], half in each of bins 1 and 2.
        let k = DelayKernel::for_cell(2.0, 1.0, -1.0, 1.0, 100);
        assert_eq!(k.offset, 1);
        assert!((k.weights[0] - 0.5).abs() < 1e-15 && (k.weights[1] - 0.5).abs() < 1e-15);
        // Triangle on [1, 3] over bins of 0.5: masses 1/8, 3/8, 3/8, 1/8.
        let k = DelayKernel::for_cell(2.0, 1.0, 1.0, 0.5, 100);
        assert_eq!(k.offset, 2);
        for (got, want) in k.weights.iter().zip([0.125, 0.375, 0.375, 0.125]) {
            assert!((got - want).abs() < 1e-12, "{:?}", k.weights);
        }
    }

    #[test]
    fn an_impulse_kernel_splits_by_overlap() {
        let k = DelayKernel::for_impulse(2.5, 1.0, 1.0, 100);
        assert_eq!(k.offset, 2);
        assert_eq!(k.weights, vec![1.0]);
        let k = DelayKernel::for_impulse(2.0, 1.0, 1.0, 100);
        assert_eq!(k.offset, 1);
        assert!((k.weights[0] - 0.5).abs() < 1e-15 && (k.weights[1] - 0.5).abs() < 1e-15);
        let mut target = vec![0.0; 4];
        k.apply(&[1.0, 2.0, 3.0], 0..3, 2.0, &mut target);
        // source[n] goes to n + 1 and n + 2 with weight 1/2 each, scaled by 2; n + 2 = 4 drops.
        assert_eq!(target, vec![0.0, 1.0, 3.0, 5.0]);
    }

    #[test]
    fn a_whole_bin_delay_without_spread_moves_energy_intact() {
        let k = DelayKernel::new(3.0, 0.0, 1.0, 100);
        assert_eq!(k.offset, 3);
        assert_eq!(k.weights, vec![1.0]);
    }

    #[test]
    fn a_fractional_delay_splits_linearly_and_conserves_energy() {
        let k = DelayKernel::new(2.25, 0.0, 1.0, 100);
        assert_eq!(k.offset, 2);
        assert!((k.weights[0] - 0.75).abs() < 1e-12 && (k.weights[1] - 0.25).abs() < 1e-12);
        let spread = DelayKernel::new(10.3, 3.7, 0.5, 100);
        assert!((spread.weights.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // Mean delay is preserved: bin m's mass sits at its centre on average, so the mean
        // arrival bin centre minus the source bin centre equals the delay.
        let mean: f64 = spread
            .weights
            .iter()
            .enumerate()
            .map(|(q, w)| (spread.offset + q as i64) as f64 * 0.5 * w)
            .sum();
        assert!((mean - 10.3).abs() < 1e-12, "{mean}");
    }
}
