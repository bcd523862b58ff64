//! Single-photon detectors: pile-up of a first-photon histogrammer and the Coates correction that
//! undoes it, afterpulsing, and the count-rate loss of a free-running detector's dead time.
//!
//! Pile-up (Coates 1968): with at most one detection per laser cycle and a Poisson mean `lambda_i`
//! of detections in bin i per cycle, bin i records a count in a cycle when nothing was detected
//! before it and something in it: `p_i = exp(-sum_(j<i) lambda_j) (1 - exp(-lambda_i))`. Over
//! `cycles` cycles the expected histogram is `cycles * p_i`; Coates inverts it bin by bin,
//! `lambda_i = -ln(1 - h_i / (cycles - sum_(j<i) h_j))`.

/// Expected histogram of a first-photon detector over `cycles` laser cycles, from the expected
/// detections per bin summed over all cycles (`mean_total[i] / cycles` per cycle).
pub fn pile_up(mean_total: &[f64], cycles: f64) -> Vec<f64> {
    let mut survive = 1.0; // probability that nothing was detected earlier in the cycle
    mean_total
        .iter()
        .map(|&m| {
            let lambda = (m / cycles).max(0.0);
            // -expm1(-x) keeps 1 - e^-x accurate for tiny x (1e-3 photons per bin and below).
            let p = survive * -(-lambda).exp_m1();
            survive *= (-lambda).exp();
            cycles * p
        })
        .collect()
}

/// The Coates estimate of the expected detections per bin (summed over cycles) from a piled-up
/// histogram; a bin that took every remaining cycle has no finite estimate and gives infinity.
pub fn coates(histogram: &[f64], cycles: f64) -> Vec<f64> {
    let mut earlier = 0.0;
    histogram
        .iter()
        .map(|&h| {
            let remaining = cycles - earlier;
            earlier += h;
            if remaining <= 0.0 || h >= remaining {
                return f64::INFINITY;
            }
            // -ln(1 - x) via ln_1p keeps the small-x end exact.
            cycles * -(-(h / remaining)).ln_1p()
        })
        .collect()
}

/// Expected afterpulses: each detection in bin i triggers, with `probability`, a false count
/// delayed by an exponential of time constant `tau_bins` (bins), spread exactly over later bins.
pub fn add_afterpulses(counts: &[f64], probability: f64, tau_bins: f64) -> Vec<f64> {
    let mut out = counts.to_vec();
    if probability <= 0.0 || tau_bins <= 0.0 {
        return out;
    }
    // Fraction of afterpulses k bins later, exact for an exponential starting at the bin's middle
    // on average: the mass of Exp(tau) in [k - 1/2, k + 1/2) with the first half-bin folded in.
    let reach = ((40.0 * tau_bins).ceil() as usize).min(counts.len());
    let cdf = |x: f64| {
        if x <= 0.0 {
            0.0
        } else {
            -(-x / tau_bins).exp_m1()
        }
    };
    let kernel: Vec<f64> = (0..=reach)
        .map(|k| cdf(k as f64 + 0.5) - cdf(k as f64 - 0.5))
        .collect();
    for (i, &c) in counts.iter().enumerate() {
        if c == 0.0 {
            continue;
        }
        for (k, w) in kernel.iter().enumerate() {
            if let Some(slot) = out.get_mut(i + k) {
                *slot += c * probability * w;
            }
        }
    }
    out
}

/// Observed count rate of a non-paralysable detector with dead time `dead_time_s` at true rate
/// `rate_hz`: `r / (1 + r tau)`.
pub fn dead_time_rate(rate_hz: f64, dead_time_s: f64) -> f64 {
    rate_hz / (1.0 + rate_hz * dead_time_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Coates undoes pile-up to rounding, from 1e-3 to 1e6 expected photons per bin per frame
    /// (at a million cycles, so up to one photon per cycle per bin).
    #[test]
    fn pile_up_and_coates_invert_each_other() {
        let cycles = 1e6;
        for &level in &[1e-3, 1.0, 1e3, 1e5, 1e6] {
            let truth: Vec<f64> = (0..64)
                .map(|i| level * (-(i as f64 - 20.0).powi(2) / 18.0).exp() + 1e-3)
                .collect();
            let piled = pile_up(&truth, cycles);
            assert!(piled.iter().all(|v| v.is_finite() && *v >= 0.0));
            let back = coates(&piled, cycles);
            for (t, b) in truth.iter().zip(&back) {
                assert!(
                    ((b - t) / t).abs() < 1e-9,
                    "level {level}: {t} came back as {b}"
                );
            }
        }
    }

    /// At high flux the histogram is skewed early: the piled-up peak moves before the true one,
    /// and the total never exceeds the number of cycles.
    #[test]
    fn pile_up_skews_early_and_saturates() {
        let truth: Vec<f64> = (0..40)
            .map(|i| 5e6 * (-(i as f64 - 20.0).powi(2) / 8.0).exp())
            .collect();
        let piled = pile_up(&truth, 1e6);
        let argmax = |v: &[f64]| {
            v.iter()
                .enumerate()
                .fold((0, f64::MIN), |b, (i, &x)| if x > b.1 { (i, x) } else { b })
                .0
        };
        assert!(argmax(&piled) < 20);
        assert!(piled.iter().sum::<f64>() <= 1e6 * (1.0 + 1e-12));
    }

    #[test]
    fn afterpulses_add_their_probability_of_counts() {
        let mut counts = vec![0.0; 200];
        counts[10] = 1000.0;
        let out = add_afterpulses(&counts, 0.02, 3.0);
        let added: f64 = out.iter().sum::<f64>() - 1000.0;
        assert!((added - 20.0).abs() < 1e-9, "{added}");
        assert!(out[..10].iter().all(|v| *v == 0.0));
    }

    #[test]
    fn dead_time_halves_the_rate_at_one_over_tau() {
        assert!((dead_time_rate(1e7, 1e-7) - 5e6).abs() < 1e-6);
    }
}
