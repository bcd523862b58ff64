//! Exact convolution of a piecewise-constant TPRF with a light envelope, integrated over output bins.
//!
//! Input bin i holds energy `E_i` spread evenly over `[t_i, t_i + w)`. Emitted at time tau, that
//! energy arrives uniformly over `[t_i + tau, t_i + w + tau)`, so the fraction arriving before time
//! c is `F_i(c) = (H(c - t_i) - H(c - t_i - w)) / w` with `H` the envelope's ramp, and output bin
//! `[c_j, c_(j+1))` receives `E_i (F_i(c_(j+1)) - F_i(c_j))`. The sums telescope, so the energy
//! landing inside the output window is conserved to rounding, whatever the pulse width.
//! When the input and output bins have the same width, the weights depend only on `j - i`: one
//! kernel, applied directly for short kernels and by FFT (realfft) for long ones.

use super::light::LightEnvelope;
use crate::tprf::TimeAxis;
use realfft::RealFftPlanner;

/// Kernel length times input length above which the FFT path is used.
const FFT_WORK_THRESHOLD: usize = 4_000_000;

/// Fraction of an input bin `[0, w)`, delayed by the envelope, arriving before time `x` after the
/// bin's start; exactly 0 before the support and exactly 1 after it, so sums telescope exactly.
fn arrived_fraction(env: &LightEnvelope, lo: f64, hi: f64, w: f64, x: f64) -> f64 {
    if x <= lo {
        0.0
    } else if x >= hi + w {
        1.0
    } else {
        env.mean_cdf(x - w, x).clamp(0.0, 1.0)
    }
}

/// Convolve `input` (energy per bin on `input_grid`) with `env` and integrate over `output`'s bins.
pub fn convolve(
    input: &[f64],
    input_grid: &TimeAxis,
    env: &LightEnvelope,
    output: &TimeAxis,
) -> Vec<f64> {
    debug_assert_eq!(input.len(), input_grid.count);
    if input_grid.same_width(output) {
        convolve_same_width(input, input_grid, env, output)
    } else {
        convolve_general(input, input_grid, env, output)
    }
}

/// Any two grids: each input bin visits the output edges its delayed copy spans.
fn convolve_general(
    input: &[f64],
    input_grid: &TimeAxis,
    env: &LightEnvelope,
    output: &TimeAxis,
) -> Vec<f64> {
    let (lo, hi) = env.support_s();
    let w = input_grid.width_s();
    let wo = output.width_s();
    let mut out = vec![0.0; output.count];
    for (i, &energy) in input.iter().enumerate() {
        if energy == 0.0 {
            continue;
        }
        let t_i = input_grid.edge_s(i);
        let first = ((t_i + lo - output.start_s()) / wo).floor();
        let last = ((t_i + w + hi - output.start_s()) / wo).ceil();
        if last < 0.0 || first >= output.count as f64 {
            continue;
        }
        let j0 = first.max(0.0) as usize;
        let j1 = (last.min(output.count as f64)) as usize;
        let mut prev = arrived_fraction(env, lo, hi, w, output.edge_s(j0) - t_i);
        for (j, slot) in out.iter_mut().enumerate().take(j1).skip(j0) {
            let next = arrived_fraction(env, lo, hi, w, output.edge_s(j + 1) - t_i);
            *slot += energy * (next - prev);
            prev = next;
        }
    }
    out
}

/// Equal widths: output bin j receives `sum_i E_i K[j - i]`, K from the offset of the two starts.
fn convolve_same_width(
    input: &[f64],
    input_grid: &TimeAxis,
    env: &LightEnvelope,
    output: &TimeAxis,
) -> Vec<f64> {
    let (lo, hi) = env.support_s();
    let w = input_grid.width_s();
    // Output edge j sits at delta + j w after input bin 0's start (and after bin i's start at
    // delta + (j - i) w): the kernel index is m = j - i.
    let delta = output.start_s() - input_grid.start_s();
    // Only m in (-inputs, outputs) can map an input bin into the window: clamping there keeps
    // the kernel no longer than the two grids together, however long the pulse.
    let m_first = (((lo - delta) / w).floor() - 1.0).max(-(input.len() as f64) - 1.0) as i64;
    let m_last = (((hi + w - delta) / w).ceil() + 1.0).min(output.count as f64 + 1.0) as i64;
    if m_last < m_first {
        return vec![0.0; output.count];
    }
    let kernel: Vec<f64> = (m_first..=m_last)
        .map(|m| {
            let a = arrived_fraction(env, lo, hi, w, delta + m as f64 * w);
            let b = arrived_fraction(env, lo, hi, w, delta + (m + 1) as f64 * w);
            b - a
        })
        .collect();
    // Full linear convolution index n = i + (m - m_first) maps to output j = n + m_first.
    let full = if kernel.len().saturating_mul(input.len()) > FFT_WORK_THRESHOLD {
        fft_convolve(input, &kernel)
    } else {
        direct_convolve(input, &kernel)
    };
    let mut out = vec![0.0; output.count];
    for (j, slot) in out.iter_mut().enumerate() {
        let n = j as i64 - m_first;
        if n >= 0 && (n as usize) < full.len() {
            *slot = full[n as usize];
        }
    }
    out
}

fn direct_convolve(a: &[f64], k: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + k.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        if x == 0.0 {
            continue;
        }
        for (m, &y) in k.iter().enumerate() {
            out[i + m] += x * y;
        }
    }
    out
}

/// Linear convolution through a zero-padded real FFT; rounding error is about 1e-16 of the
/// largest value, against the direct sum's 1e-16 of each value.
pub(crate) fn fft_convolve(a: &[f64], k: &[f64]) -> Vec<f64> {
    let n_out = a.len() + k.len() - 1;
    let n = n_out.next_power_of_two();
    let mut planner = RealFftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(n);
    let inverse = planner.plan_fft_inverse(n);
    let mut pa = vec![0.0; n];
    pa[..a.len()].copy_from_slice(a);
    let mut pk = vec![0.0; n];
    pk[..k.len()].copy_from_slice(k);
    let mut fa = forward.make_output_vec();
    let mut fk = forward.make_output_vec();
    // The lengths are the plan's own, so these cannot fail; fall back to the direct sum if the
    // library ever says otherwise rather than panic.
    if forward.process(&mut pa, &mut fa).is_err() || forward.process(&mut pk, &mut fk).is_err() {
        return direct_convolve(a, k);
    }
    for (x, y) in fa.iter_mut().zip(&fk) {
        *x *= y;
    }
    let mut out = inverse.make_output_vec();
    if inverse.process(&mut fa, &mut out).is_err() {
        return direct_convolve(a, k);
    }
    let scale = 1.0 / n as f64;
    out.truncate(n_out);
    for v in &mut out {
        *v *= scale;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::light::SampledEnvelope;
    use crate::sensor::special::normal_cdf;

    fn envelopes(bin_s: f64) -> Vec<LightEnvelope> {
        vec![
            LightEnvelope::Impulse {
                delay_s: 0.3 * bin_s,
            },
            LightEnvelope::Gaussian {
                center_s: 5.0 * bin_s,
                fwhm_s: 2.0 * bin_s,
            },
            LightEnvelope::Rect {
                start_s: 0.25 * bin_s,
                width_s: 3.3 * bin_s,
            },
            LightEnvelope::ExpGaussian {
                center_s: 2.0 * bin_s,
                fwhm_s: 1.0 * bin_s,
                tau_s: 2.0 * bin_s,
            },
            LightEnvelope::Sampled(
                SampledEnvelope::new(0.1 * bin_s, 0.7 * bin_s, &[1.0, 4.0, 2.0, 0.5, 0.25])
                    .unwrap(),
            ),
        ]
    }

    /// Every envelope conserves the energy that lands in the window, on the same grid and on a
    /// different one, to rounding (1e-12 relative).
    #[test]
    fn every_envelope_conserves_energy() {
        let bin = 1e-10;
        let grid = TimeAxis::from_seconds(0.0, bin, 50);
        let input: Vec<f64> = (0..50)
            .map(|i| {
                if (10..20).contains(&i) {
                    1.0 + i as f64
                } else {
                    0.0
                }
            })
            .collect();
        let total: f64 = input.iter().sum();
        let coarse = TimeAxis::from_seconds(-3.3e-10, 0.37 * bin, 400);
        for env in envelopes(bin) {
            for out_grid in [TimeAxis::from_seconds(0.0, bin, 200), coarse] {
                let out = convolve(&input, &grid, &env, &out_grid);
                let sum: f64 = out.iter().sum();
                assert!(
                    ((sum - total) / total).abs() < 1e-12,
                    "{env:?} onto {out_grid:?}: {sum} vs {total}"
                );
                let worst = out.iter().cloned().fold(0.0, f64::min);
                assert!(worst >= -1e-13 * total, "{env:?}: {worst}");
            }
        }
    }

    /// An impulse TPRF (all energy in one narrow bin) through a Gaussian gives the Gaussian's bin
    /// integrals, Phi differences of the closed form, to 1e-9 of the peak.
    #[test]
    fn impulse_through_gaussian_gives_the_gaussian() {
        let fine = 1e-15; // the "impulse" bin, 1/1000 of the output bin
        let input_grid = TimeAxis::from_seconds(2e-12, fine, 1);
        let (mu, fwhm) = (50e-12, 12e-12);
        let env = LightEnvelope::Gaussian {
            center_s: mu,
            fwhm_s: fwhm,
        };
        let out_grid = TimeAxis::from_seconds(0.0, 1e-12, 150);
        let out = convolve(&[1.0], &input_grid, &env, &out_grid);
        let sigma = fwhm / crate::sensor::light::FWHM_PER_SIGMA;
        let t0 = 2e-12 + 0.5 * fine + mu;
        for (j, v) in out.iter().enumerate() {
            let (a, b) = (out_grid.edge_s(j), out_grid.edge_s(j + 1));
            let expect = normal_cdf((b - t0) / sigma) - normal_cdf((a - t0) / sigma);
            // A box of width 1e-15 instead of a point shifts the CDF by at most w^2/(24 sigma^2).
            assert!((v - expect).abs() < 1e-9, "bin {j}: {v} vs {expect}");
        }
    }

    /// A pulse 10^9 bins long on a short grid neither allocates 10^9 weights nor loses the flat
    /// top's exact value.
    #[test]
    fn a_pulse_far_longer_than_the_window_is_cheap_and_exact() {
        let grid = TimeAxis::from_seconds(0.0, 1e-12, 4);
        let env = LightEnvelope::Rect {
            start_s: -0.5e-3,
            width_s: 1e-3,
        };
        let out = convolve(&[1.0, 1.0, 1.0, 1.0], &grid, &env, &grid);
        // Every output bin sees the rectangle's density 1/(1e-3 s) times 1e-12 s per input bin,
        // summed over the input bins that overlap it in time (all 4 land with weight 1e-9 each).
        // Kernel weights are differences of CDF means near 0.5, each good to about 1e-16
        // absolute, so 1e-9 comes back to about 1e-7 relative.
        for v in &out {
            assert!((v - 4e-9).abs() < 4e-15, "{v}");
        }
    }

    /// The FFT path agrees with the direct sum to 1e-12 of the largest value.
    #[test]
    fn fft_and_direct_agree() {
        let a: Vec<f64> = (0..3000).map(|i| ((i * 37) % 101) as f64).collect();
        let k: Vec<f64> = (0..700).map(|i| (-(i as f64) / 90.0).exp()).collect();
        let d = direct_convolve(&a, &k);
        let f = fft_convolve(&a, &k);
        let max = d.iter().cloned().fold(0.0, f64::max);
        for (x, y) in d.iter().zip(&f) {
            assert!((x - y).abs() < 1e-12 * max);
        }
    }

    /// Extreme widths: a pulse 1000 times narrower and 1000 times wider than a bin stay finite,
    /// conserve energy, and the wide one reproduces the rectangle's flat top.
    #[test]
    fn pulses_far_narrower_and_wider_than_a_bin() {
        let bin = 1e-10;
        let grid = TimeAxis::from_seconds(0.0, bin, 1);
        let narrow = LightEnvelope::Gaussian {
            center_s: 10.0 * bin,
            fwhm_s: bin / 1000.0,
        };
        let out_grid = TimeAxis::from_seconds(0.0, bin, 30);
        let out = convolve(&[1.0], &grid, &narrow, &out_grid);
        // A bin-wide box delayed by exactly 10 bins lands in bin 10, split with bin 9 and 11 only
        // by the pulse's tiny width.
        assert!((out[10] - 1.0).abs() < 1e-3 && out.iter().all(|v| v.is_finite()));
        assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-12);

        let wide = LightEnvelope::Rect {
            start_s: 0.0,
            width_s: 1000.0 * bin,
        };
        let out_grid = TimeAxis::from_seconds(0.0, bin, 1100);
        let out = convolve(&[1.0], &grid, &wide, &out_grid);
        assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Flat top: 1/1000 per bin away from the two ramps.
        for v in &out[5..995] {
            assert!((v - 1e-3).abs() < 1e-12, "{v}");
        }
    }
}
