//! Emission time profiles: when a light's pulse leaves it, spread exactly over the time bins.

use crate::scene::Emission;
use crate::tprf::TimeAxis;
use crate::units::path_m_from_s;

/// A Gaussian is cut at this many standard deviations; the mass beyond (about 1e-15) is below f64
/// resolution of the total.
const GAUSSIAN_CUT_SIGMA: f64 = 8.0;

impl Emission {
    /// Earliest and latest emission time with nonzero weight, seconds.
    pub fn support_s(&self) -> (f64, f64) {
        match *self {
            Emission::Impulse { delay_s } => (delay_s, delay_s),
            Emission::Rect { start_s, width_s } => (start_s, start_s + width_s),
            Emission::Gaussian { center_s, fwhm_s } => {
                let reach = GAUSSIAN_CUT_SIGMA * sigma_of_fwhm(fwhm_s);
                (center_s - reach, center_s + reach)
            }
        }
    }

    /// Add `value` to the bins a pulse reaches after travelling `path_m`, each bin weighted by
    /// the share of the emission profile that lands in it. Weights of a profile inside the window
    /// sum to 1; mass outside the window is dropped (it is outside what was asked for).
    #[inline]
    pub fn spread(
        &self,
        axis: &TimeAxis,
        path_m: f64,
        value: f64,
        mut add: impl FnMut(usize, f64),
    ) {
        match *self {
            Emission::Impulse { delay_s } => {
                if let Some(bin) = axis.bin_of_path_m(path_m + path_m_from_s(delay_s)) {
                    add(bin, value);
                }
            }
            _ => {
                let (lo_s, hi_s) = self.support_s();
                let lo = path_m + path_m_from_s(lo_s);
                let hi = path_m + path_m_from_s(hi_s);
                let first = ((lo - axis.start_m) / axis.width_m).floor().max(0.0);
                let last = ((hi - axis.start_m) / axis.width_m)
                    .floor()
                    .min(axis.count as f64 - 1.0);
                if !(first <= last) {
                    return;
                }
                let cdf = |bin_edge_m: f64| self.cdf_path_m(bin_edge_m - path_m);
                let (first, last) = (first as usize, last as usize);
                let mut below = cdf(axis.bin_start_m(first));
                for bin in first..=last {
                    let above = cdf(axis.bin_start_m(bin + 1));
                    let w = above - below;
                    if w > 0.0 {
                        add(bin, value * w);
                    }
                    below = above;
                }
            }
        }
    }

    /// Fraction of the pulse emitted before the light has travelled `delay_m` (as optical path).
    fn cdf_path_m(&self, delay_m: f64) -> f64 {
        match *self {
            Emission::Impulse { delay_s } => (delay_m >= path_m_from_s(delay_s)) as u8 as f64,
            Emission::Rect { start_s, width_s } => {
                ((delay_m - path_m_from_s(start_s)) / path_m_from_s(width_s)).clamp(0.0, 1.0)
            }
            Emission::Gaussian { center_s, fwhm_s } => {
                let sigma = path_m_from_s(sigma_of_fwhm(fwhm_s));
                let z = (delay_m - path_m_from_s(center_s)) / sigma;
                if z.abs() > GAUSSIAN_CUT_SIGMA {
                    (z > 0.0) as u8 as f64
                } else {
                    0.5 * libm::erfc(-z / std::f64::consts::SQRT_2)
                }
            }
        }
    }
}

fn sigma_of_fwhm(fwhm: f64) -> f64 {
    fwhm / (2.0 * (2.0 * std::f64::consts::LN_2).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spread_all(e: Emission, axis: &TimeAxis, path_m: f64) -> Vec<f64> {
        let mut bins = vec![0.0; axis.count];
        e.spread(axis, path_m, 1.0, |b, w| bins[b] += w);
        bins
    }

    #[test]
    fn an_impulse_lands_in_one_bin_after_its_delay() {
        let axis = TimeAxis::from_path_m(0.0, 0.1, 100);
        let bins = spread_all(Emission::Impulse { delay_s: 1e-9 }, &axis, 1.05);
        // 1.05 m + 0.2998 m = 1.3498 m -> bin 13.
        assert_eq!(bins[13], 1.0);
        assert_eq!(bins.iter().sum::<f64>(), 1.0);
    }

    #[test]
    fn a_rectangle_spreads_in_proportion_to_overlap() {
        let axis = TimeAxis::from_path_m(0.0, 1.0, 10);
        let width_s = crate::units::s_from_path_m(2.0);
        let bins = spread_all(
            Emission::Rect {
                start_s: 0.0,
                width_s,
            },
            &axis,
            3.5,
        );
        assert!(
            (bins[3] - 0.25).abs() < 1e-12
                && (bins[4] - 0.5).abs() < 1e-12
                && (bins[5] - 0.25).abs() < 1e-12
        );
    }

    #[test]
    fn a_gaussian_conserves_energy_and_is_centred() {
        let axis = TimeAxis::from_path_m(0.0, 0.01, 400);
        let fwhm_s = crate::units::s_from_path_m(0.2);
        let bins = spread_all(
            Emission::Gaussian {
                center_s: 0.0,
                fwhm_s,
            },
            &axis,
            2.0,
        );
        let total: f64 = bins.iter().sum();
        assert!((total - 1.0).abs() < 1e-12, "total {total}");
        let mean: f64 = bins
            .iter()
            .enumerate()
            .map(|(i, w)| (i as f64 + 0.5) * 0.01 * w)
            .sum();
        assert!((mean - 2.0).abs() < 1e-9, "mean {mean}");
    }
}
