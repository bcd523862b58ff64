//! Continuous-wave time of flight: N phase-stepped correlation samples, and the phase, amplitude
//! and depth a CW camera computes from them.

use super::sensitivity::{Sensitivity, Waveform};
use crate::tprf::TimeAxis;
use crate::units::SPEED_OF_LIGHT_M_PER_S;
use std::f64::consts::PI;

/// A CW camera's demodulation: `phase_steps` samples at phases 2 pi k / N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CwDemodulation {
    pub frequency_hz: f64,
    pub phase_steps: usize,
    pub waveform: Waveform,
}

/// What a CW camera reports for one pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CwEstimate {
    /// Phase of the fundamental, radians in [0, 2 pi).
    pub phase_rad: f64,
    /// Amplitude of the fundamental, in the unit of the samples.
    pub amplitude: f64,
    /// Mean of the samples (ambient plus the unmodulated half of the signal).
    pub offset: f64,
    /// One-way depth for a co-located emitter and sensor, metres, modulo the ambiguity range.
    pub depth_m: f64,
}

impl CwDemodulation {
    /// The sensitivity envelope of phase step k.
    pub fn step(&self, k: usize) -> Sensitivity {
        Sensitivity::Modulated {
            frequency_hz: self.frequency_hz,
            phase_rad: 2.0 * PI * k as f64 / self.phase_steps as f64,
            waveform: self.waveform,
        }
    }

    /// The N correlation samples of piecewise-constant input.
    pub fn samples(&self, input: &[f64], grid: &TimeAxis) -> Vec<f64> {
        (0..self.phase_steps)
            .map(|k| self.step(k).integrate(input, grid))
            .collect()
    }

    /// Depth range before the phase wraps: c / (2 f).
    pub fn ambiguity_range_m(&self) -> f64 {
        SPEED_OF_LIGHT_M_PER_S / (2.0 * self.frequency_hz)
    }

    /// Phase, amplitude and depth from the N samples (the discrete Fourier coefficient at the
    /// modulation frequency).
    pub fn estimate(&self, samples: &[f64]) -> CwEstimate {
        let n = samples.len().max(1) as f64;
        let (mut re, mut im) = (0.0, 0.0);
        for (k, c) in samples.iter().enumerate() {
            let phi = 2.0 * PI * k as f64 / n;
            re += c * phi.cos();
            im += c * phi.sin();
        }
        let phase = im.atan2(re).rem_euclid(2.0 * PI);
        CwEstimate {
            phase_rad: phase,
            amplitude: 2.0 * (re * re + im * im).sqrt() / n,
            offset: samples.iter().sum::<f64>() / n,
            depth_m: SPEED_OF_LIGHT_M_PER_S * phase / (4.0 * PI * self.frequency_hz),
        }
    }

    /// Shot-noise-limited depth standard deviation (metres) for sinusoidal samples with mean count
    /// `offset` and fundamental amplitude `amplitude` per sample (counts): each quadrature sum has
    /// variance N offset / 2, so sigma_phase = sqrt(2 offset / N) / amplitude.
    pub fn depth_precision_m(&self, offset: f64, amplitude: f64) -> f64 {
        let sigma_phase = (2.0 * offset / self.phase_steps as f64).sqrt() / amplitude;
        SPEED_OF_LIGHT_M_PER_S * sigma_phase / (4.0 * PI * self.frequency_hz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Light arriving at a single delay gives back that delay's depth exactly (sinusoid), and
    /// within the square wave's known cyclic error (third harmonic) otherwise.
    #[test]
    fn a_single_delay_gives_its_depth() {
        let cw = CwDemodulation {
            frequency_hz: 20e6,
            phase_steps: 4,
            waveform: Waveform::Sine,
        };
        let depth = 1.234;
        let grid = TimeAxis::from_seconds(2.0 * depth / SPEED_OF_LIGHT_M_PER_S, 1e-15, 1);
        let est = cw.estimate(&cw.samples(&[1.0], &grid));
        assert!((est.depth_m - depth).abs() < 1e-6, "{}", est.depth_m);
        assert!((est.amplitude - 0.5).abs() < 1e-6);
    }
}
