//! Analog front ends: a low-pass of stated order, and the ADC (offset, bits, full scale, clipping).
//!
//! The low-pass is `order` identical first-order sections in cascade, each with its corner set so
//! the whole chain is 3 dB down at `bandwidth_hz`. Driven by piecewise-constant input it is
//! discretised exactly (zero-order hold): the state after a bin of width w is
//! `x' = Phi x + Gamma u`, with Phi for a Jordan chain `e^-a a^(j-k) / (j-k)!` and Gamma the
//! chain's step response, a = w / tau.

use super::SensorError;

/// `order` cascaded first-order sections, 3 dB down at `bandwidth_hz` overall.
#[derive(Debug, Clone, PartialEq)]
pub struct LowPass {
    pub bandwidth_hz: f64,
    pub order: usize,
}

impl LowPass {
    /// Time constant of each section: the chain's response is (1 + (f/fc)^2)^(-n/2), so
    /// fc = bandwidth / sqrt(2^(1/n) - 1).
    pub fn section_tau_s(&self) -> f64 {
        let n = self.order.max(1) as f64;
        let fc = self.bandwidth_hz / (2f64.powf(1.0 / n) - 1.0).sqrt();
        1.0 / (2.0 * std::f64::consts::PI * fc)
    }

    /// Filter a piecewise-constant signal given as bin averages; returns the output at the end
    /// of each bin (the filter's state is continuous, so these are exact point values).
    pub fn filter_bin_ends(&self, averages: &[f64], width_s: f64) -> Vec<f64> {
        let n = self.order.max(1);
        let a = width_s / self.section_tau_s();
        let ea = (-a).exp();
        // Phi[j][k] for j >= k depends on j - k only: e^-a a^d / d!.
        let mut phi = vec![0.0; n];
        let mut term = ea;
        for (d, slot) in phi.iter_mut().enumerate() {
            *slot = term;
            term *= a / (d + 1) as f64;
        }
        // Gamma_j = 1 - e^-a sum_(m <= j) a^m / m!  (stage index j from 0).
        let mut gamma = vec![0.0; n];
        let mut partial = 0.0;
        for (j, slot) in gamma.iter_mut().enumerate() {
            partial += phi[j];
            *slot = 1.0 - partial;
        }
        let mut state = vec![0.0; n];
        let mut next = vec![0.0; n];
        averages
            .iter()
            .map(|&u| {
                for j in 0..n {
                    let mut v = gamma[j] * u;
                    for k in 0..=j {
                        v += phi[j - k] * state[k];
                    }
                    next[j] = v;
                }
                std::mem::swap(&mut state, &mut next);
                state[n - 1]
            })
            .collect()
    }
}

/// An ADC: `bits` over `full_scale_v` volts starting at `offset_v`; values outside clip to the
/// first or last code.
#[derive(Debug, Clone, PartialEq)]
pub struct Adc {
    pub bits: u32,
    pub full_scale_v: f64,
    pub offset_v: f64,
}

impl Adc {
    pub fn validated(self) -> Result<Self, SensorError> {
        if !(1..=32).contains(&self.bits) {
            return Err(SensorError::invalid(
                "adc bits",
                format!("must be 1 to 32, got {}", self.bits),
            ));
        }
        if !(self.full_scale_v.is_finite() && self.full_scale_v > 0.0) {
            return Err(SensorError::invalid(
                "adc full_scale_v",
                format!("must be positive, got {}", self.full_scale_v),
            ));
        }
        if !self.offset_v.is_finite() {
            return Err(SensorError::invalid(
                "adc offset_v",
                "must be finite".into(),
            ));
        }
        Ok(self)
    }

    pub fn max_code(&self) -> f64 {
        (2f64.powi(self.bits as i32)) - 1.0
    }

    pub fn volts_per_code(&self) -> f64 {
        self.full_scale_v / (self.max_code() + 1.0)
    }

    /// The code for `volts`, rounded to nearest and clipped; NaN gives code 0.
    pub fn code(&self, volts: f64) -> f64 {
        let c = ((volts - self.offset_v) / self.volts_per_code()).round();
        if c.is_nan() {
            0.0
        } else {
            c.clamp(0.0, self.max_code())
        }
    }

    /// The voltage a code stands for (the middle of its step).
    pub fn volts(&self, code: f64) -> f64 {
        self.offset_v + code * self.volts_per_code()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The step response of one section at the end of bins of width w is 1 - e^(-t/tau), and the
    /// whole chain settles to the input (unit DC gain).
    #[test]
    fn step_response_is_exact() {
        let lp = LowPass {
            bandwidth_hz: 100e6,
            order: 1,
        };
        let tau = lp.section_tau_s();
        assert!((tau - 1.0 / (2.0 * std::f64::consts::PI * 100e6)).abs() < 1e-20);
        let out = lp.filter_bin_ends(&[1.0; 50], 0.3e-9);
        for (i, y) in out.iter().enumerate() {
            let t = 0.3e-9 * (i + 1) as f64;
            assert!((y - (1.0 - (-t / tau).exp())).abs() < 1e-12);
        }
        let lp4 = LowPass {
            bandwidth_hz: 100e6,
            order: 4,
        };
        let settled = lp4.filter_bin_ends(&[2.0; 2000], 0.1e-9);
        assert!((settled[1999] - 2.0).abs() < 1e-9);
        // Order-2 step response is 1 - e^-x (1 + x): the Jordan-chain closed form.
        let lp2 = LowPass {
            bandwidth_hz: 50e6,
            order: 2,
        };
        let tau2 = lp2.section_tau_s();
        let out2 = lp2.filter_bin_ends(&[1.0; 30], 1e-9);
        for (i, y) in out2.iter().enumerate() {
            let x = 1e-9 * (i + 1) as f64 / tau2;
            assert!((y - (1.0 - (-x).exp() * (1.0 + x))).abs() < 1e-12);
        }
    }

    /// A sinusoid at the bandwidth comes out 3 dB down (order 3), measured on the output.
    #[test]
    fn the_corner_is_3_db_down() {
        let lp = LowPass {
            bandwidth_hz: 10e6,
            order: 3,
        };
        let dt = 0.1e-9;
        let input: Vec<f64> = (0..40_000)
            .map(|i| (2.0 * std::f64::consts::PI * 10e6 * (i as f64 + 0.5) * dt).sin())
            .collect();
        let out = lp.filter_bin_ends(&input, dt);
        let peak = out[20_000..].iter().cloned().fold(0.0, f64::max);
        // Bin averaging of a 1000-sample period costs (sinc) well under 1e-5.
        assert!((peak - 0.5f64.sqrt()).abs() < 2e-3, "{peak}");
    }

    #[test]
    fn adc_rounds_and_clips() {
        let adc = Adc {
            bits: 8,
            full_scale_v: 2.56,
            offset_v: -1.28,
        }
        .validated()
        .unwrap();
        assert_eq!(adc.code(-5.0), 0.0);
        assert_eq!(adc.code(5.0), 255.0);
        assert_eq!(adc.code(0.0), 128.0);
        assert_eq!(adc.code(f64::NAN), 0.0);
        assert!((adc.volts(128.0)).abs() < 1e-12);
        assert!(
            Adc {
                bits: 0,
                full_scale_v: 1.0,
                offset_v: 0.0
            }
            .validated()
            .is_err()
        );
    }
}
