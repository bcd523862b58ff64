//! The noiseless voltage a scope readout's front end makes, as a piecewise-linear trace with
//! exact integrals: what an oscilloscope's samples average over (a mock scope acquires from
//! it; a comparison builds its expectation of a scope record from it).

use super::SensorError;
use super::pipeline::{MAX_SIGNAL_BINS, Readout, Sensor};
use crate::tprf::TimeAxis;

/// Values every `step_s` from `start_s`, linear between them, zero before the first and falling
/// linearly to zero one step after the last.
#[derive(Debug, Clone, PartialEq)]
pub struct VoltageTrace {
    pub start_s: f64,
    pub step_s: f64,
    pub volts: Vec<f64>,
    /// `cumulative[k]`: the integral from the first value to value k, in volt-steps.
    cumulative: Vec<f64>,
}

impl VoltageTrace {
    /// The trace with values `volts` every `step_s` from `start_s`.
    pub fn new(start_s: f64, step_s: f64, volts: Vec<f64>) -> Self {
        let mut cumulative = Vec::with_capacity(volts.len() + 1);
        let mut sum = 0.0;
        cumulative.push(0.0);
        for (k, &v) in volts.iter().enumerate() {
            let next = volts.get(k + 1).copied().unwrap_or(0.0);
            sum += 0.5 * (v + next);
            cumulative.push(sum);
        }
        VoltageTrace {
            start_s,
            step_s,
            volts,
            cumulative,
        }
    }

    /// The largest magnitude, volts (what an autoscale looks at).
    pub fn peak_v(&self) -> f64 {
        self.volts.iter().copied().fold(0.0, |m, v| m.max(v.abs()))
    }

    /// The integral of the trace from its start to `t_s`, volt-seconds: exact for the
    /// piecewise-linear trace.
    pub fn integral_to(&self, t_s: f64) -> f64 {
        let x = (t_s - self.start_s) / self.step_s;
        if x.is_nan() || x <= 0.0 {
            return 0.0;
        }
        let n = self.volts.len();
        if x >= n as f64 {
            return self.cumulative[n] * self.step_s;
        }
        let k = x.floor() as usize;
        let f = x - k as f64;
        let a = self.volts[k];
        let b = self.volts.get(k + 1).copied().unwrap_or(0.0);
        (self.cumulative[k] + a * f + 0.5 * (b - a) * f * f) * self.step_s
    }

    /// The mean of the trace over `from_s..to_s` (its value there when the span is empty).
    pub fn mean_over(&self, from_s: f64, to_s: f64) -> f64 {
        let span = to_s - from_s;
        if span.is_nan() || span <= 0.0 {
            return self.at(from_s);
        }
        (self.integral_to(to_s) - self.integral_to(from_s)) / span
    }

    /// The value at `t_s`, linearly interpolated.
    pub fn at(&self, t_s: f64) -> f64 {
        let x = (t_s - self.start_s) / self.step_s;
        // Before the trace, or not a number at all.
        if x.is_nan() || x < 0.0 {
            return 0.0;
        }
        let i = x.floor() as usize;
        let f = x - i as f64;
        match (self.volts.get(i), self.volts.get(i + 1)) {
            (Some(&a), Some(&b)) => a + (b - a) * f,
            (Some(&a), None) => a * (1.0 - f),
            _ => 0.0,
        }
    }
}

impl Sensor {
    /// The noiseless voltage at the scope input from one pixel's bins (energy per bin of
    /// `width_s` from `start_s`, J m^-2 per J emitted), padded after the light by the low-pass's
    /// decay so no tail is cut (see [`Sensor::scope_input_volts`]). Only for a scope readout.
    pub fn scope_trace(
        &self,
        start_s: f64,
        width_s: f64,
        energy_per_bin: &[f64],
    ) -> Result<VoltageTrace, SensorError> {
        // Room after the light for the filter's decay (a few time constants per section).
        let tail = match &self.readout {
            Readout::Scope { lowpass, .. } => {
                10.0 * lowpass.section_tau_s() * lowpass.order.max(1) as f64
            }
            _ => 0.0,
        };
        let pad = ((tail / width_s).ceil() as usize).min(MAX_SIGNAL_BINS);
        let mut bins = energy_per_bin.to_vec();
        bins.resize(energy_per_bin.len() + pad, 0.0);
        let grid = TimeAxis::from_seconds(start_s, width_s, bins.len());
        let (extended, volts) = self.scope_input_volts(&bins, &grid)?;
        // Values are at bin ends: the first one belongs to the end of the first bin.
        Ok(VoltageTrace::new(
            extended.start_s() + extended.width_s(),
            extended.width_s(),
            volts,
        ))
    }
}
