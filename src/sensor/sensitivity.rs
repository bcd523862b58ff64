//! Sensitivity envelopes: how much a measurement counts light arriving at each time, integrated
//! exactly against piecewise-constant input through each envelope's antiderivative.
//!
//! A bin holding energy E over `[a, a + w)` contributes `E (S(a + w) - S(a)) / w` with `S` the
//! antiderivative of the sensitivity: exact for any envelope, so a gate edge or a modulation period
//! shorter than a bin aliases nothing.

use super::SensorError;
use crate::tprf::TimeAxis;
use std::f64::consts::PI;

/// Shape of a continuous-wave modulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waveform {
    /// `(1 + cos(2 pi f t - phase)) / 2`.
    Sine,
    /// 1 where `cos(2 pi f t - phase) > 0`, else 0 (50 % duty).
    Square,
}

/// One measurement's weight over arrival time (dimensionless, between 0 and 1).
#[derive(Debug, Clone, PartialEq)]
pub enum Sensitivity {
    /// 1 on `[start_s, start_s + width_s)`, 0 elsewhere (a histogram bin, a TCSPC channel).
    Box { start_s: f64, width_s: f64 },
    /// A gate: rises linearly from 0 at `open_s` to 1 over `rise_s`, stays open `flat_s`, falls to
    /// 0 over `fall_s`.
    Gate {
        open_s: f64,
        rise_s: f64,
        flat_s: f64,
        fall_s: f64,
    },
    /// Continuous-wave demodulation at `frequency_hz` with phase offset `phase_rad`.
    Modulated {
        frequency_hz: f64,
        phase_rad: f64,
        waveform: Waveform,
    },
    /// Piecewise-constant weights, one per sample of `grid`.
    Sampled { grid: TimeAxis, weights: Vec<f64> },
}

/// Antiderivative of a linear ramp from 0 at 0 to 1 at `r`, continued as 1: zero at and before 0.
fn ramp_integral(x: f64, r: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if r > 0.0 && x < r {
        x * x / (2.0 * r)
    } else {
        x - 0.5 * r
    }
}

impl Sensitivity {
    pub fn validated(self) -> Result<Self, SensorError> {
        let finite = |what: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(SensorError::invalid(
                    what,
                    format!("must be finite, got {v}"),
                ))
            }
        };
        let non_negative = |what: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(SensorError::invalid(
                    what,
                    format!("must be >= 0 and finite, got {v}"),
                ))
            }
        };
        match &self {
            Sensitivity::Box { start_s, width_s } => {
                finite("box start_s", *start_s)?;
                non_negative("box width_s", *width_s)?;
            }
            Sensitivity::Gate {
                open_s,
                rise_s,
                flat_s,
                fall_s,
            } => {
                finite("gate open_s", *open_s)?;
                non_negative("gate rise_s", *rise_s)?;
                non_negative("gate flat_s", *flat_s)?;
                non_negative("gate fall_s", *fall_s)?;
            }
            Sensitivity::Modulated {
                frequency_hz,
                phase_rad,
                ..
            } => {
                if !(frequency_hz.is_finite() && *frequency_hz > 0.0) {
                    return Err(SensorError::invalid(
                        "modulation frequency_hz",
                        format!("must be positive, got {frequency_hz}"),
                    ));
                }
                finite("modulation phase", *phase_rad)?;
            }
            Sensitivity::Sampled { grid, weights } => {
                if weights.len() != grid.count {
                    return Err(SensorError::invalid(
                        "sampled sensitivity",
                        format!("{} weights for {} samples", weights.len(), grid.count),
                    ));
                }
                if let Some(v) = weights.iter().find(|v| !v.is_finite()) {
                    return Err(SensorError::invalid(
                        "sampled sensitivity weights",
                        format!("must be finite, got {v}"),
                    ));
                }
            }
        }
        Ok(self)
    }

    /// The antiderivative `S(t)` (seconds), zero far before the envelope starts.
    pub fn antiderivative(&self, t: f64) -> f64 {
        match self {
            Sensitivity::Box { start_s, width_s } => (t - start_s).clamp(0.0, *width_s),
            Sensitivity::Gate {
                open_s,
                rise_s,
                flat_s,
                fall_s,
            } => {
                // Trapezoid = rising ramp at open minus falling ramp starting after the flat top.
                let x = t - open_s;
                ramp_integral(x, *rise_s) - ramp_integral(x - rise_s - flat_s, *fall_s)
            }
            Sensitivity::Modulated {
                frequency_hz,
                phase_rad,
                waveform,
            } => {
                let f = *frequency_hz;
                match waveform {
                    Waveform::Sine => {
                        0.5 * t
                            + ((2.0 * PI * f * t - phase_rad).sin() + phase_rad.sin())
                                / (4.0 * PI * f)
                    }
                    Waveform::Square => {
                        // High while the cycle position u (in periods) has fractional part < 1/2.
                        let u = f * t - phase_rad / (2.0 * PI) + 0.25;
                        let whole = u.floor();
                        (0.5 * whole + (u - whole).min(0.5)) / f
                    }
                }
            }
            Sensitivity::Sampled { grid, weights } => {
                let x = (t - grid.start_s()) / grid.width_s();
                if x.is_nan() || x <= 0.0 {
                    return 0.0;
                }
                let k = (x.floor() as usize).min(weights.len());
                let mut s: f64 = weights[..k].iter().sum::<f64>() * grid.width_s();
                if k < weights.len() {
                    s += weights[k] * (x - k as f64) * grid.width_s();
                }
                s
            }
        }
    }

    /// Weight at time t, for plots and point checks.
    pub fn weight(&self, t: f64) -> f64 {
        match self {
            Sensitivity::Modulated {
                frequency_hz,
                phase_rad,
                waveform: Waveform::Sine,
            } => 0.5 * (1.0 + (2.0 * PI * frequency_hz * t - phase_rad).cos()),
            _ => {
                let h = 1e-18_f64.max(t.abs() * 1e-12);
                (self.antiderivative(t + h) - self.antiderivative(t - h)) / (2.0 * h)
            }
        }
    }

    /// `sum_i E_i (S(b_i) - S(a_i)) / w` over the bins of `input` on `grid`.
    pub fn integrate(&self, input: &[f64], grid: &TimeAxis) -> f64 {
        let w = grid.width_s();
        let mut previous = self.antiderivative(grid.start_s());
        let mut sum = 0.0;
        for (i, &e) in input.iter().enumerate() {
            let next = self.antiderivative(grid.edge_s(i + 1));
            if e != 0.0 {
                sum += e * (next - previous) / w;
            }
            previous = next;
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat input of total E over a window that contains the whole envelope measures E times
    /// the envelope's area over the window length: checks each antiderivative's total.
    #[test]
    fn envelopes_integrate_to_their_area() {
        let grid = TimeAxis::from_seconds(0.0, 1e-10, 100); // 10 ns window
        let input = vec![1.0; 100]; // 100 units, 10 per ns
        let rate_per_s = 100.0 / 10e-9;
        let cases = [
            (
                Sensitivity::Box {
                    start_s: 1.05e-9,
                    width_s: 2e-9,
                },
                2e-9,
            ),
            (
                Sensitivity::Gate {
                    open_s: 1.03e-9,
                    rise_s: 0.5e-9,
                    flat_s: 2e-9,
                    fall_s: 1e-9,
                },
                0.25e-9 + 2e-9 + 0.5e-9,
            ),
            // 10 whole periods of a 1 GHz modulation: half the time on, either waveform.
            (
                Sensitivity::Modulated {
                    frequency_hz: 1e9,
                    phase_rad: 0.7,
                    waveform: Waveform::Sine,
                },
                5e-9,
            ),
            (
                Sensitivity::Modulated {
                    frequency_hz: 1e9,
                    phase_rad: 0.7,
                    waveform: Waveform::Square,
                },
                5e-9,
            ),
            (
                Sensitivity::Sampled {
                    grid: TimeAxis::from_seconds(2e-9, 0.33e-9, 3),
                    weights: vec![1.0, 0.5, 0.25],
                },
                0.33e-9 * 1.75,
            ),
        ];
        for (s, area_s) in cases {
            let got = s.clone().validated().unwrap().integrate(&input, &grid);
            let expect = rate_per_s * area_s;
            assert!(
                ((got - expect) / expect).abs() < 1e-9,
                "{s:?}: {got} vs {expect}"
            );
        }
    }

    /// A gate edge inside one bin weighs that bin by the exact overlap, not a point sample.
    #[test]
    fn a_box_narrower_than_a_bin_takes_its_share() {
        let grid = TimeAxis::from_seconds(0.0, 1.0, 3);
        let s = Sensitivity::Box {
            start_s: 1.25,
            width_s: 0.5,
        };
        assert!((s.integrate(&[0.0, 8.0, 0.0], &grid) - 4.0).abs() < 1e-12);
    }
}
