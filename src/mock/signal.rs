//! The analog voltage at a mock scope's input, and how the mock's ADC samples it.
//!
//! The voltage comes from a rendered TPRF through a front end: by default the sensor model's
//! (`scope-photodiode`: [`AnalogSignal::from_sensor`], its pulse envelope, quantum
//! efficiency, aperture, transimpedance and low-pass), or, where a test wants its one-line
//! closed form, a deliberately small model ([`SignalModel`]: pulse energy, a Gaussian pulse, a
//! photodiode's area and responsivity, a transimpedance, a one-pole low-pass). Sampling, noise
//! and the dialect's 8-bit codes are the scope's: they follow the settings a client sends.

use crate::capture::SignalModel;
use crate::random::SampleRng;
use crate::sensor::VoltageTrace;

/// The small model's standard numbers (its struct is the capture manifest's record of them).
impl Default for SignalModel {
    fn default() -> Self {
        SignalModel {
            pulse_energy_j: 1e-6,
            pulse_fwhm_s: 1e-9,
            detector_area_m2: 1e-6,
            responsivity_a_per_w: 0.5,
            transimpedance_ohm: 1e4,
            bandwidth_hz: 350e6,
        }
    }
}

/// The noiseless voltage at the scope input (the sensor's [`VoltageTrace`]), and how the mock
/// samples it.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalogSignal {
    pub trace: VoltageTrace,
    /// A DC offset the lit channel sees on top of the light (a simulated rig's unknown).
    pub offset_v: f64,
}

/// What one acquisition's noise is drawn from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Volts rms of one acquisition; averaging N of them divides it by sqrt N.
    pub v_rms: f64,
    pub seed: u64,
    pub shot: u64,
}

impl AnalogSignal {
    /// Build the signal from a TPRF's bins (`energy_per_bin` per joule emitted, per unit area of
    /// detector, bins of `width_s` from `start_s`).
    pub fn from_tprf(
        start_s: f64,
        width_s: f64,
        energy_per_bin: &[f64],
        model: SignalModel,
    ) -> Self {
        let step_s = width_s;
        let sigma_s = model.pulse_fwhm_s / (8.0 * std::f64::consts::LN_2).sqrt();
        let tau_s = 1.0 / (2.0 * std::f64::consts::PI * model.bandwidth_hz);
        // Pad before by the pulse's reach and after by it and the filter's decay.
        let before = (5.0 * sigma_s / step_s).ceil() as usize;
        let after = before + (8.0 * tau_s / step_s).ceil() as usize;
        let n = energy_per_bin.len() + before + after;
        // Irradiance from each bin as a rate, then the pulse: a Gaussian kernel summing to one.
        let half = before;
        let kernel: Vec<f64> = (0..=2 * half)
            .map(|k| {
                let t = (k as f64 - half as f64) * step_s;
                (-0.5 * (t / sigma_s).powi(2)).exp()
            })
            .collect();
        let norm: f64 = kernel.iter().sum();
        let volts_per_w_m2 =
            model.detector_area_m2 * model.responsivity_a_per_w * model.transimpedance_ohm;
        let mut volts = vec![0.0; n];
        for (i, &e) in energy_per_bin.iter().enumerate() {
            if e == 0.0 {
                continue;
            }
            let rate = e * model.pulse_energy_j / step_s * volts_per_w_m2 / norm;
            for (k, &w) in kernel.iter().enumerate() {
                volts[i + k] += rate * w;
            }
        }
        // One-pole low-pass, exact for a signal held constant over each step.
        let a = (-step_s / tau_s).exp();
        let mut y = 0.0;
        for v in &mut volts {
            y = a * y + (1.0 - a) * *v;
            *v = y;
        }
        AnalogSignal::new(start_s - before as f64 * step_s, step_s, volts)
    }

    /// The signal with values `volts` every `step_s` from `start_s`.
    pub fn new(start_s: f64, step_s: f64, volts: Vec<f64>) -> Self {
        AnalogSignal {
            trace: VoltageTrace::new(start_s, step_s, volts),
            offset_v: 0.0,
        }
    }

    /// Build the signal through a sensor's scope front end (see
    /// [`Sensor::scope_trace`](crate::sensor::Sensor::scope_trace)).
    pub fn from_sensor(
        start_s: f64,
        width_s: f64,
        energy_per_bin: &[f64],
        sensor: &crate::sensor::Sensor,
    ) -> Result<Self, crate::sensor::SensorError> {
        Ok(AnalogSignal {
            trace: sensor.scope_trace(start_s, width_s, energy_per_bin)?,
            offset_v: 0.0,
        })
    }

    /// The largest value, volts (what an autoscale looks at).
    pub fn peak_v(&self) -> f64 {
        self.trace.peak_v() + self.offset_v.abs()
    }

    /// The signal as a rig with `rig`'s unknowns delivers it: delayed, scaled and offset.
    pub fn through_rig(self, rig: &crate::capture::MockRig) -> Self {
        let t = self.trace;
        AnalogSignal {
            trace: VoltageTrace::new(
                t.start_s + rig.cable_delay_s,
                t.step_s,
                t.volts.iter().map(|v| v * rig.gain).collect(),
            ),
            offset_v: self.offset_v + rig.offset_v,
        }
    }

    /// One acquisition of `points` samples, the first centred on `t0_s`, every `dt_s`: each
    /// sample is the signal's mean over its own interval (an ADC's track-and-hold fed by a band-
    /// limited input, decimated by averaging), so the record keeps the signal's area exactly at
    /// any rate and equals the point values where the signal is smooth on the scale of `dt_s`.
    /// Unlit channels see only noise; `averages` acquisitions are averaged.
    pub fn acquire(
        &self,
        t0_s: f64,
        dt_s: f64,
        points: usize,
        noise: Noise,
        averages: u32,
        lit: bool,
    ) -> Vec<f64> {
        let sigma = noise.v_rms / f64::from(averages.max(1)).sqrt();
        (0..points)
            .map(|i| {
                let t = t0_s + i as f64 * dt_s;
                let clean = if lit {
                    self.trace.mean_over(t - 0.5 * dt_s, t + 0.5 * dt_s) + self.offset_v
                } else {
                    0.0
                };
                clean + sigma * gaussian(noise.seed, noise.shot, i as u64)
            })
            .collect()
    }
}

/// A standard normal number keyed by (seed, shot, sample), by Box-Muller.
fn gaussian(seed: u64, shot: u64, sample: u64) -> f64 {
    let mut rng = SampleRng::new(seed, shot, sample);
    let u1 = 1.0 - rng.next_f64(); // in (0, 1]
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_bin_becomes_a_pulse_of_the_right_area() {
        let model = SignalModel::default();
        let mut bins = vec![0.0; 100];
        bins[50] = 1e-2;
        let s = AnalogSignal::from_tprf(0.0, 1e-11, &bins, model);
        // Area under volts (V s) = energy * pulse energy * area * responsivity * gain: the pulse
        // and the filter both keep area; the padding holds the tails.
        let area: f64 = s.trace.volts.iter().sum::<f64>() * s.trace.step_s;
        let expected = 1e-2 * 1e-6 * 1e-6 * 0.5 * 1e4;
        assert!((area / expected - 1.0).abs() < 1e-3, "{area} vs {expected}");
        // The filter delays the peak, never advances it.
        let peak = (0..s.trace.volts.len())
            .max_by(|&a, &b| s.trace.volts[a].total_cmp(&s.trace.volts[b]))
            .unwrap();
        assert!(s.trace.start_s + peak as f64 * s.trace.step_s >= 50.0 * 1e-11);
        assert_eq!(s.trace.at(-1.0), 0.0);
        assert_eq!(s.trace.at(1.0), 0.0);
    }

    #[test]
    fn through_the_scope_photodiode_preset_a_bin_keeps_its_charge() {
        let loaded = crate::sensor::load_sensor("scope-photodiode").expect("built-in preset");
        let sensor = &loaded.sensor;
        let mut bins = vec![0.0; 200];
        bins[50] = 1e-2;
        let s = AnalogSignal::from_sensor(0.0, 1e-10, &bins, sensor).expect("scope readout");
        // Area under volts = charge x load: energy x electrons per value x cycles x e x R. The
        // pulse and the low-pass keep area; the padding holds the tails.
        let crate::sensor::Readout::Scope {
            transimpedance_ohm, ..
        } = sensor.readout
        else {
            panic!("scope-photodiode has a scope readout")
        };
        let expected = 1e-2
            * sensor.electrons_per_value()
            * sensor.cycles
            * crate::sensor::pipeline::ELEMENTARY_CHARGE_C
            * transimpedance_ohm;
        let area: f64 = s.trace.volts.iter().sum::<f64>() * s.trace.step_s;
        assert!((area / expected - 1.0).abs() < 1e-3, "{area} vs {expected}");
        // The pulse is centred 2 ns after the bin (5 ns): nothing long before it, next to
        // nothing (its Gaussian flank) just before it, the peak after it.
        let peak = s.trace.volts.iter().copied().fold(0.0, f64::max);
        assert_eq!(s.trace.at(1e-9), 0.0);
        assert!(s.trace.at(4.5e-9) < 1e-9 * peak);
        assert!(s.trace.at(7.5e-9) > 0.1 * peak);
    }

    #[test]
    fn noise_is_seeded_and_averaging_shrinks_it() {
        let s = AnalogSignal::from_tprf(0.0, 1e-11, &[0.0; 4], SignalModel::default());
        let noise = |shot| Noise {
            v_rms: 2e-3,
            seed: 1,
            shot,
        };
        let a = s.acquire(0.0, 1e-9, 20_000, noise(3), 1, true);
        assert_eq!(a, s.acquire(0.0, 1e-9, 20_000, noise(3), 1, true));
        assert_ne!(a, s.acquire(0.0, 1e-9, 20_000, noise(4), 1, true));
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        // 20 000 draws: the rms is within 3% (about 6 standard errors of 0.5%).
        assert!((rms(&a) / 2e-3 - 1.0).abs() < 0.03);
        let b = s.acquire(0.0, 1e-9, 20_000, noise(3), 16, true);
        assert!((rms(&b) / 0.5e-3 - 1.0).abs() < 0.03);
    }

    #[test]
    fn sampling_at_any_rate_keeps_the_area_and_the_smooth_values() {
        let model = SignalModel::default();
        let mut bins = vec![0.0; 400];
        bins[100] = 1e-2;
        bins[101] = 5e-3;
        let s = AnalogSignal::from_tprf(0.0, 1e-11, &bins, model);
        // The integral of the piecewise-linear signal: trapezoids, the last falling to zero.
        let area = (s.trace.volts.iter().sum::<f64>() - 0.5 * s.trace.volts[0]) * s.trace.step_s;
        let quiet = Noise {
            v_rms: 0.0,
            seed: 0,
            shot: 0,
        };
        // From 10 ps (finer than the grid) to 2 ns (coarser than the pulse): the sum of the
        // samples times the interval is the area to 1e-9, as the samples are exact means.
        for dt in [1e-11, 7e-11, 2.5e-10, 1e-9, 2e-9] {
            let points = (30e-9 / dt) as usize;
            let record = s.acquire(-10e-9 + dt / 2.0, dt, points, quiet, 1, true);
            let sampled: f64 = record.iter().sum::<f64>() * dt;
            assert!(
                (sampled / area - 1.0).abs() < 1e-9,
                "{dt}: {sampled} vs {area}"
            );
        }
        // On the grid's own scale, a mean over one step is within 1% of the peak of the value.
        let fine = s.acquire(
            s.trace.start_s,
            s.trace.step_s,
            s.trace.volts.len(),
            quiet,
            1,
            true,
        );
        let peak = s.peak_v();
        for (i, (&m, &v)) in fine.iter().zip(&s.trace.volts).enumerate() {
            assert!((m - v).abs() < 1e-2 * peak, "{i}: {m} vs {v}");
        }
    }
}
