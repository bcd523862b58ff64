//! How well a fitted simulation explains a measurement, bin by bin: root-mean-square error (also
//! normalised by the measurement's range), Pearson correlation, the fit's chi-square or deviance
//! per degree of freedom, the peak's time error (bins, picoseconds and millimetres of optical
//! path), the earth mover's distance between the two signals' shapes, and the share of the
//! measured signal each bounce layer of the simulation accounts for.

use super::nuisance::NuisanceFit;
use super::shift::ShiftableCurve;
use crate::units::SPEED_OF_LIGHT_M_PER_S;

/// The agreement of one measured record with its fitted model.
#[derive(Debug, Clone, PartialEq)]
pub struct Agreement {
    pub rmse: f64,
    /// RMSE over the measurement's range (max - min).
    pub nrmse: f64,
    pub pearson_r: f64,
    /// Chi-square (Gaussian noise) or deviance (Poisson) per degree of freedom: near 1 when the
    /// model explains the record to within its noise.
    pub goodness_per_dof: f64,
    /// Model peak minus measured peak, bins (sub-bin, from the log-parabola through the top three).
    pub peak_error_bins: f64,
    pub peak_error_ps: f64,
    /// The peak error as optical path, millimetres (c x time; a one-way distance is half this).
    pub peak_error_path_mm: f64,
    /// Earth mover's distance between the measured and modelled signals above the fitted floor,
    /// each normalised to unit area, in bins.
    pub emd_bins: f64,
}

/// Sub-bin peak position of a curve, in bins from its first bin's start + 0.5 (bin centres at
/// integers): the vertex of the parabola through the logarithms of the largest bin and its two
/// neighbours, exact for a sampled Gaussian. At the ends, or where the top is not a maximum of
/// the parabola, the largest bin's index.
pub fn sub_bin_peak(h: &[f64]) -> f64 {
    let k = h
        .iter()
        .enumerate()
        .fold(
            (0, f64::NEG_INFINITY),
            |b, (i, &v)| if v > b.1 { (i, v) } else { b },
        )
        .0;
    if k == 0 || k + 1 >= h.len() {
        return k as f64;
    }
    let l = |v: f64| v.max(1e-12).ln();
    let (a, b, c) = (l(h[k - 1]), l(h[k]), l(h[k + 1]));
    let den = a - 2.0 * b + c;
    if den < 0.0 {
        k as f64 + 0.5 * (a - c) / den
    } else {
        k as f64
    }
}

/// Pearson correlation of two equally long curves (NaN when either is constant).
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()) as f64;
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

/// Earth mover's distance between two non-negative curves on the same bins, each normalised to
/// unit area, in bins: the integral of the difference of their cumulative distributions. None
/// when either has no area.
pub fn earth_movers_distance(a: &[f64], b: &[f64]) -> Option<f64> {
    let (ta, tb): (f64, f64) = (a.iter().sum(), b.iter().sum());
    if !(ta > 0.0 && tb > 0.0) {
        return None;
    }
    let (mut ca, mut cb, mut sum) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        ca += x / ta;
        cb += y / tb;
        sum += (ca - cb).abs();
    }
    Some(sum)
}

/// The agreement of `measured` with `fit`'s model, on bins of `bin_width_s`.
pub fn agreement(measured: &[f64], fit: &NuisanceFit, bin_width_s: f64) -> Agreement {
    let model = &fit.model;
    let n = measured.len() as f64;
    let rmse = (measured
        .iter()
        .zip(model)
        .map(|(h, m)| (h - m) * (h - m))
        .sum::<f64>()
        / n)
        .sqrt();
    let (lo, hi) = measured
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let peak_error_bins = sub_bin_peak(model) - sub_bin_peak(measured);
    let above =
        |v: &[f64]| -> Vec<f64> { v.iter().map(|x| (x - fit.background).max(0.0)).collect() };
    Agreement {
        rmse,
        nrmse: rmse / (hi - lo),
        pearson_r: pearson(measured, model),
        goodness_per_dof: fit.goodness / fit.dof.max(1) as f64,
        peak_error_bins,
        peak_error_ps: peak_error_bins * bin_width_s * 1e12,
        peak_error_path_mm: peak_error_bins * bin_width_s * SPEED_OF_LIGHT_M_PER_S * 1e3,
        emd_bins: earth_movers_distance(&above(measured), &above(model)).unwrap_or(f64::NAN),
    }
}

/// What share of the measured signal above the fitted floor, inside bins `window`, each bounce
/// layer of the simulation accounts for under the fit (gain and offset applied to the layer
/// alone). `layers` are the fine-binned layers (`per_bin` fine bins per measured bin) whose sum is
/// the simulation that was fitted. Shares add up to the model's share of the signal, 1 when the
/// model matches the measured area in the window.
pub fn layer_shares(
    measured: &[f64],
    fit: &NuisanceFit,
    layers: &[Vec<f64>],
    per_bin: usize,
    window: std::ops::Range<usize>,
) -> Vec<f64> {
    let window = window.start.min(measured.len())..window.end.min(measured.len());
    let signal: f64 = measured[window.clone()]
        .iter()
        .map(|h| h - fit.background)
        .sum();
    let n = measured.len();
    let (mut values, mut slopes) = (vec![0.0; n], vec![0.0; n]);
    layers
        .iter()
        .map(|layer| {
            ShiftableCurve::new(layer, per_bin).shifted(fit.shift_bins, &mut values, &mut slopes);
            fit.gain * values[window.clone()].iter().sum::<f64>() / signal
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::nuisance::{FitSettings, NoiseModel, fit_nuisance};

    #[test]
    fn sub_bin_peak_is_exact_for_a_sampled_gaussian() {
        let h: Vec<f64> = (0..20)
            .map(|i| (-(i as f64 - 7.3).powi(2) / (2.0 * 1.5f64.powi(2))).exp())
            .collect();
        assert!((sub_bin_peak(&h) - 7.3).abs() < 1e-9);
    }

    #[test]
    fn emd_of_a_shifted_spike_is_the_shift() {
        let mut a = vec![0.0; 10];
        let mut b = vec![0.0; 10];
        a[2] = 5.0;
        b[6] = 1.0;
        assert_eq!(earth_movers_distance(&a, &b), Some(4.0));
        assert_eq!(earth_movers_distance(&a, &[0.0; 10]), None);
    }

    #[test]
    fn a_perfect_fit_scores_perfectly_and_layer_shares_add_up() {
        // Two layers, the second a delayed, weaker echo; measurement = 300 x their sum + 2.
        let fine = 4;
        let bump = |c: f64, a: f64| -> Vec<f64> {
            (0..64 * fine)
                .map(|i| a * (-((i as f64 + 0.5) / fine as f64 - c).powi(2) / 2.0).exp())
                .collect()
        };
        let layers = vec![bump(20.0, 1.0), bump(30.0, 0.25)];
        let sum: Vec<f64> = (0..64 * fine)
            .map(|i| layers[0][i] + layers[1][i])
            .collect();
        let measured: Vec<f64> = (0..64)
            .map(|i| 300.0 * sum[i * fine..(i + 1) * fine].iter().sum::<f64>() + 2.0)
            .collect();
        let fit = fit_nuisance(
            &measured,
            &sum,
            fine,
            NoiseModel::Poisson,
            &FitSettings::default(),
        )
        .unwrap();
        let a = agreement(&measured, &fit, 100e-12);
        assert!(a.nrmse < 1e-7 && (a.pearson_r - 1.0).abs() < 1e-12, "{a:?}");
        assert!(a.peak_error_bins.abs() < 1e-6 && a.emd_bins < 1e-6, "{a:?}");
        let shares = layer_shares(&measured, &fit, &layers, fine, 0..64);
        // The echo has a quarter of the amplitude at the same width: a fifth of the signal.
        assert!(
            (shares[0] - 0.8).abs() < 1e-6 && (shares[1] - 0.2).abs() < 1e-6,
            "{shares:?}"
        );
    }
}
