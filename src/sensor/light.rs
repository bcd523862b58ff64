//! Light envelopes: the emitted pulse's shape in time, as a unit-mass distribution of emission time.
//!
//! Every envelope is described to the convolution by its *ramp* `H(z) = E[max(z - tau, 0)]`, the
//! second antiderivative of its density. The integral of (piecewise-constant TPRF * envelope) over
//! a bin is a second difference of `H`, so a closed form for `H` makes the convolution exact on the
//! bin grid for any pulse width, with no sampling of the pulse.

use super::SensorError;
use super::special::{ln_erfc, normal_cdf, normal_pdf, normal_ramp};
use std::f64::consts::SQRT_2;

/// FWHM of a Gaussian in units of its standard deviation: 2 sqrt(2 ln 2).
pub const FWHM_PER_SIGMA: f64 = 2.354_820_045_030_949_3;

/// Standard deviations beyond which a Gaussian's ramp equals its asymptote to double precision
/// (the tail mass beyond 12 sigma is below 2e-33).
const GAUSS_REACH_SIGMAS: f64 = 12.0;

/// The pulse's time profile, normalised to unit energy (the pulse energy is a separate setting).
#[derive(Debug, Clone, PartialEq)]
pub enum LightEnvelope {
    /// All the energy at `delay_s`.
    Impulse { delay_s: f64 },
    /// A Gaussian centred on `center_s` with full width at half maximum `fwhm_s`.
    Gaussian { center_s: f64, fwhm_s: f64 },
    /// Constant power from `start_s` for `width_s`.
    Rect { start_s: f64, width_s: f64 },
    /// Exponentially modified Gaussian: a Gaussian (centre, FWHM) convolved with a one-sided
    /// exponential of time constant `tau_s`, the usual shape of a laser diode with a slow tail.
    ExpGaussian {
        center_s: f64,
        fwhm_s: f64,
        tau_s: f64,
    },
    /// A measured envelope: power constant over each of `mass.len()` samples of `width_s` from
    /// `start_s` (a histogram such as the TMF8820 reference channel), normalised to unit sum.
    Sampled(SampledEnvelope),
}

/// A piecewise-constant envelope with the prefix sums that make its ramp O(1) to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledEnvelope {
    pub start_s: f64,
    pub width_s: f64,
    /// Fraction of the energy in each sample; sums to 1.
    pub mass: Vec<f64>,
    /// `cum_mass[k]` = sum of mass[..k]; `cum_moment[k]` = sum of mass[j] * (centre of sample j).
    cum_mass: Vec<f64>,
    cum_moment: Vec<f64>,
}

fn check_finite(what: &str, v: f64) -> Result<f64, SensorError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(SensorError::invalid(
            what,
            format!("must be a finite number, got {v}"),
        ))
    }
}

fn check_positive(what: &str, v: f64) -> Result<f64, SensorError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(SensorError::invalid(
            what,
            format!("must be a positive finite number, got {v}"),
        ))
    }
}

impl SampledEnvelope {
    /// From non-negative sample values (any scale); refuses negative, non-finite or all-zero input.
    pub fn new(start_s: f64, width_s: f64, values: &[f64]) -> Result<Self, SensorError> {
        check_finite("envelope start_s", start_s)?;
        check_positive("envelope width_s", width_s)?;
        if let Some((i, v)) = values
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
        {
            return Err(SensorError::invalid(
                "envelope values",
                format!("sample {i} is {v}; samples must be finite and not negative"),
            ));
        }
        let sum: f64 = values.iter().sum();
        if !(sum > 0.0 && sum.is_finite()) {
            return Err(SensorError::invalid(
                "envelope values",
                "need at least one positive sample (and a finite sum)".to_string(),
            ));
        }
        let mass: Vec<f64> = values.iter().map(|v| v / sum).collect();
        let mut cum_mass = Vec::with_capacity(mass.len() + 1);
        let mut cum_moment = Vec::with_capacity(mass.len() + 1);
        let (mut m, mut mm) = (0.0, 0.0);
        cum_mass.push(0.0);
        cum_moment.push(0.0);
        for (k, &p) in mass.iter().enumerate() {
            m += p;
            mm += p * (start_s + (k as f64 + 0.5) * width_s);
            cum_mass.push(m);
            cum_moment.push(mm);
        }
        Ok(SampledEnvelope {
            start_s,
            width_s,
            mass,
            cum_mass,
            cum_moment,
        })
    }

    /// Energy fraction emitted before `t`: piecewise linear, exact.
    pub fn cdf(&self, t: f64) -> f64 {
        let x = (t - self.start_s) / self.width_s;
        if x.is_nan() || x <= 0.0 {
            return 0.0;
        }
        let k = (x.floor() as usize).min(self.mass.len());
        let frac = if k < self.mass.len() {
            self.mass[k] * (x - k as f64)
        } else {
            0.0
        };
        self.cum_mass[k] + frac
    }

    fn ramp(&self, z: f64) -> f64 {
        let x = (z - self.start_s) / self.width_s;
        if x.is_nan() || x <= 0.0 {
            return 0.0;
        }
        let n = self.mass.len();
        let k = (x.floor() as usize).min(n);
        // Samples wholly before z contribute (z - their centre); the one containing z its partial
        // ramp (z - a)^2 / (2 w) times its mass.
        let mut h = self.cum_mass[k] * z - self.cum_moment[k];
        if k < n {
            let a = self.start_s + k as f64 * self.width_s;
            h += self.mass[k] * (z - a) * (z - a) / (2.0 * self.width_s);
        }
        h
    }
}

impl LightEnvelope {
    /// Checks every parameter (finite, widths positive) so later arithmetic cannot produce NaN.
    pub fn validated(self) -> Result<Self, SensorError> {
        match &self {
            LightEnvelope::Impulse { delay_s } => {
                check_finite("impulse delay_s", *delay_s)?;
            }
            LightEnvelope::Gaussian { center_s, fwhm_s } => {
                check_finite("gaussian center_s", *center_s)?;
                check_positive("gaussian fwhm_s", *fwhm_s)?;
            }
            LightEnvelope::Rect { start_s, width_s } => {
                check_finite("rect start_s", *start_s)?;
                check_positive("rect width_s", *width_s)?;
            }
            LightEnvelope::ExpGaussian {
                center_s,
                fwhm_s,
                tau_s,
            } => {
                check_finite("exp_gaussian center_s", *center_s)?;
                check_positive("exp_gaussian fwhm_s", *fwhm_s)?;
                check_positive("exp_gaussian tau_s", *tau_s)?;
            }
            LightEnvelope::Sampled(_) => {}
        }
        Ok(self)
    }

    /// `E[max(z - tau, 0)]`, tau the emission time: 0 before the pulse, `z - mean` after it.
    pub fn ramp(&self, z: f64) -> f64 {
        match self {
            LightEnvelope::Impulse { delay_s } => (z - delay_s).max(0.0),
            LightEnvelope::Gaussian { center_s, fwhm_s } => {
                let sigma = fwhm_s / FWHM_PER_SIGMA;
                sigma * normal_ramp((z - center_s) / sigma)
            }
            LightEnvelope::Rect { start_s, width_s } => {
                let x = z - start_s;
                if x <= 0.0 {
                    0.0
                } else if x < *width_s {
                    x * x / (2.0 * width_s)
                } else {
                    x - 0.5 * width_s
                }
            }
            LightEnvelope::ExpGaussian {
                center_s,
                fwhm_s,
                tau_s,
            } => {
                let sigma = fwhm_s / FWHM_PER_SIGMA;
                let u = (z - center_s) / sigma;
                let gauss_ramp = sigma * normal_ramp(u);
                // H = H_gauss - tau (Phi(u) - A), A = exp(-(z-mu)/tau + s^2/2) Phi(u - s) with
                // s = sigma / tau; A is evaluated in logs because its two factors over- and
                // underflow together far before the pulse.
                let s = sigma / tau_s;
                let ln_a =
                    -u * s + 0.5 * s * s + ln_erfc((s - u) / SQRT_2) - std::f64::consts::LN_2;
                let a = ln_a.exp();
                (gauss_ramp - tau_s * (normal_cdf(u) - a)).max(0.0)
            }
            LightEnvelope::Sampled(env) => env.ramp(z),
        }
    }

    /// Mean emission time.
    pub fn mean_s(&self) -> f64 {
        match self {
            LightEnvelope::Impulse { delay_s } => *delay_s,
            LightEnvelope::Gaussian { center_s, .. } => *center_s,
            LightEnvelope::Rect { start_s, width_s } => start_s + 0.5 * width_s,
            LightEnvelope::ExpGaussian {
                center_s, tau_s, ..
            } => center_s + tau_s,
            LightEnvelope::Sampled(env) => *env.cum_moment.last().unwrap_or(&env.start_s),
        }
    }

    /// An interval outside which the density is zero (or below 1e-30 of its mass): `ramp` is 0
    /// before it and `z - mean` after it.
    pub fn support_s(&self) -> (f64, f64) {
        match self {
            LightEnvelope::Impulse { delay_s } => (*delay_s, *delay_s),
            LightEnvelope::Gaussian { center_s, fwhm_s } => {
                let reach = GAUSS_REACH_SIGMAS * fwhm_s / FWHM_PER_SIGMA;
                (center_s - reach, center_s + reach)
            }
            LightEnvelope::Rect { start_s, width_s } => (*start_s, start_s + width_s),
            LightEnvelope::ExpGaussian {
                center_s,
                fwhm_s,
                tau_s,
            } => {
                let reach = GAUSS_REACH_SIGMAS * fwhm_s / FWHM_PER_SIGMA;
                // exp(-70) < 4e-31 of the tail is left beyond.
                (center_s - reach, center_s + reach + 70.0 * tau_s)
            }
            LightEnvelope::Sampled(env) => (
                env.start_s,
                env.start_s + env.width_s * env.mass.len() as f64,
            ),
        }
    }

    /// Mean of the CDF over `[a, b]`: `(H(b) - H(a)) / (b - a)` computed without the cancellation
    /// of that difference when `b - a` is far below the pulse's own scale (a pulse 10^9 bins wide
    /// keeps about 1e-16 absolute precision here instead of none). Piecewise-linear CDFs are
    /// integrated piece by piece (exact), smooth ones by 4-point Gauss-Legendre when the interval
    /// is under a tenth of their scale (error below 1e-15 there), else by the ramp difference.
    pub fn mean_cdf(&self, a: f64, b: f64) -> f64 {
        let span = b - a;
        if span.is_nan() || span <= 0.0 {
            return self.cdf(a);
        }
        let ramp_difference = || (self.ramp(b) - self.ramp(a)) / span;
        // At most 6 knots fall inside (see the Sampled case), so the cuts live on the stack: this
        // runs for every (input bin, output edge) pair of a convolution.
        let linear_pieces = |knots: &mut dyn Iterator<Item = f64>| {
            let mut cuts = [0.0f64; 10];
            let mut n = 0;
            cuts[n] = a;
            n += 1;
            for k in knots.filter(|k| *k > a && *k < b) {
                if n < cuts.len() - 1 {
                    cuts[n] = k;
                    n += 1;
                }
            }
            cuts[n] = b;
            n += 1;
            let mut sum = 0.0;
            for pair in cuts[..n].windows(2) {
                // The CDF is linear on each piece: its midpoint value times the length is exact.
                let (x0, x1) = (pair[0], pair[1]);
                sum += (x1 - x0) * self.cdf(0.5 * (x0 + x1));
            }
            sum / span
        };
        match self {
            LightEnvelope::Impulse { delay_s } => ((b - delay_s) / span).clamp(0.0, 1.0),
            LightEnvelope::Rect { start_s, width_s } => {
                linear_pieces(&mut [*start_s, start_s + width_s].into_iter())
            }
            LightEnvelope::Sampled(env) => {
                if span <= 4.0 * env.width_s {
                    let first = ((a - env.start_s) / env.width_s).floor().max(0.0) as usize;
                    let last = (((b - env.start_s) / env.width_s).ceil().max(0.0) as usize)
                        .min(env.mass.len());
                    linear_pieces(&mut (first..=last).map(|k| env.start_s + k as f64 * env.width_s))
                } else {
                    ramp_difference()
                }
            }
            LightEnvelope::Gaussian { fwhm_s, .. } | LightEnvelope::ExpGaussian { fwhm_s, .. } => {
                let sigma = fwhm_s / FWHM_PER_SIGMA;
                let scale = match self {
                    LightEnvelope::ExpGaussian { tau_s, .. } => sigma.min(*tau_s),
                    _ => sigma,
                };
                if span < 0.1 * scale {
                    const NODES: [f64; 4] = [
                        -0.861_136_311_594_052_6,
                        -0.339_981_043_584_856_3,
                        0.339_981_043_584_856_3,
                        0.861_136_311_594_052_6,
                    ];
                    const WEIGHTS: [f64; 4] = [
                        0.347_854_845_137_453_9,
                        0.652_145_154_862_546_1,
                        0.652_145_154_862_546_1,
                        0.347_854_845_137_453_9,
                    ];
                    let mid = 0.5 * (a + b);
                    NODES
                        .iter()
                        .zip(WEIGHTS)
                        .map(|(x, w)| w * self.cdf(mid + 0.5 * span * x))
                        .sum::<f64>()
                        * 0.5
                } else {
                    ramp_difference()
                }
            }
        }
    }

    /// Energy fraction emitted before time `t` (the CDF), as the slope of the ramp; used by tests
    /// and by users plotting the pulse.
    pub fn cdf(&self, t: f64) -> f64 {
        match self {
            LightEnvelope::Impulse { delay_s } => {
                if t >= *delay_s {
                    1.0
                } else {
                    0.0
                }
            }
            LightEnvelope::Gaussian { center_s, fwhm_s } => {
                normal_cdf((t - center_s) / (fwhm_s / FWHM_PER_SIGMA))
            }
            LightEnvelope::Rect { start_s, width_s } => ((t - start_s) / width_s).clamp(0.0, 1.0),
            LightEnvelope::ExpGaussian {
                center_s,
                fwhm_s,
                tau_s,
            } => {
                let sigma = fwhm_s / FWHM_PER_SIGMA;
                let u = (t - center_s) / sigma;
                let s = sigma / tau_s;
                let ln_a =
                    -u * s + 0.5 * s * s + ln_erfc((s - u) / SQRT_2) - std::f64::consts::LN_2;
                (normal_cdf(u) - ln_a.exp()).clamp(0.0, 1.0)
            }
            LightEnvelope::Sampled(env) => env.cdf(t),
        }
    }

    /// Peak density's neighbourhood is not needed by the model; the density itself is, for plots.
    pub fn density(&self, t: f64) -> f64 {
        match self {
            LightEnvelope::Impulse { .. } => 0.0,
            LightEnvelope::Gaussian { center_s, fwhm_s } => {
                let sigma = fwhm_s / FWHM_PER_SIGMA;
                normal_pdf((t - center_s) / sigma) / sigma
            }
            _ => {
                // Central difference of the CDF over a tiny step: plots only.
                let (lo, hi) = self.support_s();
                let h = ((hi - lo) * 1e-6).max(1e-18);
                (self.cdf(t + h) - self.cdf(t - h)) / (2.0 * h)
            }
        }
    }
}

/// A sensor's optical reference channel (a histogram of the emitted pulse, such as the TMF8820's
/// `reference_hist`) as this record's light envelope, in place of a preset's mean: the floor (the
/// median of the first `floor_bins` bins, which the pulse has not reached) is removed, those bins
/// are zeroed, negative values clipped, and the rest is one sample per histogram bin from
/// `start_s`. Refuses a reference with no signal above its floor.
pub fn reference_envelope(
    reference: &[f64],
    floor_bins: usize,
    start_s: f64,
    bin_width_s: f64,
) -> Result<LightEnvelope, SensorError> {
    reference_samples(reference, floor_bins, start_s, bin_width_s).map(LightEnvelope::Sampled)
}

/// The samples of [`reference_envelope`], for callers that need them as such.
pub fn reference_samples(
    reference: &[f64],
    floor_bins: usize,
    start_s: f64,
    bin_width_s: f64,
) -> Result<SampledEnvelope, SensorError> {
    let mut head: Vec<f64> = reference.iter().take(floor_bins).copied().collect();
    if head.iter().any(|v| !v.is_finite()) {
        return Err(SensorError::invalid(
            "reference histogram",
            "a floor bin is not a finite count".to_string(),
        ));
    }
    head.sort_by(|a, b| a.total_cmp(b));
    let floor = head.get(head.len() / 2).copied().unwrap_or(0.0);
    let values: Vec<f64> = reference
        .iter()
        .enumerate()
        .map(|(i, v)| {
            if i < floor_bins {
                0.0
            } else {
                (v - floor).max(0.0)
            }
        })
        .collect();
    SampledEnvelope::new(start_s, bin_width_s, &values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reference_histogram_becomes_its_own_envelope() {
        // Floor 3 in the first four bins; the pulse above it in bins 4-6.
        let reference = [3.0, 2.0, 4.0, 3.0, 13.0, 33.0, 8.0, 1.0];
        let env = reference_envelope(&reference, 4, 0.0, 1.0).unwrap();
        let LightEnvelope::Sampled(s) = &env else {
            panic!("a sampled envelope")
        };
        // Floor removed (3), negatives clipped, floor bins zeroed: 10, 30, 5 of 45.
        let expect = [
            0.0,
            0.0,
            0.0,
            0.0,
            10.0 / 45.0,
            30.0 / 45.0,
            5.0 / 45.0,
            0.0,
        ];
        for (a, b) in s.mass.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15, "{:?}", s.mass);
        }
        assert!(reference_envelope(&[5.0; 8], 4, 0.0, 1.0).is_err());
        assert!(reference_envelope(&[f64::NAN; 8], 4, 0.0, 1.0).is_err());
    }

    fn emg() -> LightEnvelope {
        LightEnvelope::ExpGaussian {
            center_s: 1e-9,
            fwhm_s: 0.3e-9,
            tau_s: 0.5e-9,
        }
    }

    /// The ramp's slope is the CDF: check a finite difference of one against the other.
    #[test]
    fn ramp_slope_is_the_cdf() {
        let sampled = LightEnvelope::Sampled(
            SampledEnvelope::new(0.2e-9, 0.1e-9, &[0.0, 1.0, 3.0, 2.0, 0.5]).unwrap(),
        );
        let envs = [
            LightEnvelope::Gaussian {
                center_s: 1e-9,
                fwhm_s: 0.2e-9,
            },
            LightEnvelope::Rect {
                start_s: 0.5e-9,
                width_s: 1e-9,
            },
            emg(),
            sampled,
        ];
        for env in &envs {
            for i in 0..40 {
                let t = 0.05e-9 * i as f64 + 0.013e-9;
                let h = 1e-15;
                let slope = (env.ramp(t + h) - env.ramp(t - h)) / (2.0 * h);
                assert!(
                    (slope - env.cdf(t)).abs() < 1e-5,
                    "{env:?} at {t}: {slope} vs {}",
                    env.cdf(t)
                );
            }
        }
    }

    /// Far after the pulse the ramp is z minus the mean (unit mass, known mean).
    #[test]
    fn ramp_after_the_pulse_is_z_minus_mean() {
        let env = emg();
        let z = 100e-9;
        assert!((env.ramp(z) - (z - 1.5e-9)).abs() < 1e-20);
        // Far before it: zero, and finite where the exponential factor alone would overflow.
        assert_eq!(env.ramp(-1.0), 0.0);
        let sharp = LightEnvelope::ExpGaussian {
            center_s: 0.0,
            fwhm_s: 1e-9,
            tau_s: 1e-15,
        };
        assert!(sharp.ramp(-5e-9).is_finite() && sharp.ramp(5e-9).is_finite());
    }

    /// The cancellation-free mean of the CDF agrees with the plain ramp difference where the
    /// latter is still accurate (spans from 1/20 of the pulse scale up).
    #[test]
    fn mean_cdf_agrees_with_the_ramp_difference() {
        let sampled = LightEnvelope::Sampled(
            SampledEnvelope::new(0.2e-9, 0.1e-9, &[0.0, 1.0, 3.0, 2.0, 0.5]).unwrap(),
        );
        let envs = [
            LightEnvelope::Gaussian {
                center_s: 1e-9,
                fwhm_s: 0.2e-9,
            },
            LightEnvelope::Rect {
                start_s: 0.5e-9,
                width_s: 1e-9,
            },
            emg(),
            sampled,
            LightEnvelope::Impulse { delay_s: 0.77e-9 },
        ];
        for env in &envs {
            for span in [5e-12, 2e-11, 1e-10, 4e-10] {
                for i in 0..30 {
                    let a = 0.06e-9 * i as f64;
                    let plain = (env.ramp(a + span) - env.ramp(a)) / span;
                    let careful = env.mean_cdf(a, a + span);
                    assert!(
                        (plain - careful).abs() < 1e-9,
                        "{env:?} [{a}, +{span}]: {plain} vs {careful}"
                    );
                }
            }
        }
    }

    #[test]
    fn bad_parameters_are_refused_by_name() {
        let err = LightEnvelope::Gaussian {
            center_s: 0.0,
            fwhm_s: -1.0,
        }
        .validated()
        .unwrap_err();
        assert!(err.to_string().contains("fwhm_s"), "{err}");
        assert!(SampledEnvelope::new(0.0, 1.0, &[0.0, 0.0]).is_err());
        assert!(SampledEnvelope::new(0.0, 1.0, &[1.0, -0.1]).is_err());
        assert!(SampledEnvelope::new(0.0, 1.0, &[1.0, f64::NAN]).is_err());
    }
}
