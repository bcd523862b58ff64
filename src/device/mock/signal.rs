//! The photodiode and scope front end of the mock instruments: from a rendered TPRF to the volts
//! a scope channel would see.
//!
//! Deliberately small: the TPRF (energy per bin per joule emitted) times the pulse energy, spread
//! by a Gaussian laser pulse, seen by a photodiode of given area and responsivity behind a
//! transimpedance amplifier, low-passed by a one-pole filter at the scope's bandwidth, plus seeded
//! Gaussian noise; the dialect's 8-bit quantisation happens where the codes are made. With a
//! sensor (`tprf mock-scope --sensor scope-photodiode`), the front end is the sensor model's
//! instead ([`AnalogSignal::from_sensor`]: its pulse envelope, quantum efficiency, aperture,
//! transimpedance and low-pass); sampling, quantisation and noise stay the mock scope's, since
//! they follow the settings a client sends it.

use crate::render::rng::SampleRng;
use serde::{Deserialize, Serialize};

/// The numbers of the front-end model, recorded in captures of simulated scenes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SignalModel {
    /// Energy of one laser pulse, joules (the TPRF is per joule emitted).
    pub pulse_energy_j: f64,
    /// Full width at half maximum of the Gaussian pulse, seconds.
    pub pulse_fwhm_s: f64,
    pub detector_area_m2: f64,
    pub responsivity_a_per_w: f64,
    pub transimpedance_ohm: f64,
    /// -3 dB bandwidth of the one-pole low-pass standing for amplifier and scope input.
    pub bandwidth_hz: f64,
    /// Noise at the scope input per acquisition, volts RMS (averaging N divides it by sqrt N).
    pub noise_v_rms: f64,
    pub seed: u64,
}

impl Default for SignalModel {
    fn default() -> Self {
        SignalModel {
            pulse_energy_j: 1e-6,
            pulse_fwhm_s: 1e-9,
            detector_area_m2: 1e-6,
            responsivity_a_per_w: 0.5,
            transimpedance_ohm: 1e4,
            bandwidth_hz: 350e6,
            noise_v_rms: 2e-3,
            seed: 1,
        }
    }
}

/// The noiseless voltage at the scope input on a fine uniform grid, zero outside it.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalogSignal {
    pub start_s: f64,
    pub step_s: f64,
    pub volts: Vec<f64>,
    pub model: SignalModel,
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
        AnalogSignal {
            start_s: start_s - before as f64 * step_s,
            step_s,
            volts,
            model,
        }
    }

    /// Build the signal through a sensor's scope front end (see
    /// [`Sensor::scope_input_volts`](crate::sensor::Sensor::scope_input_volts)); `model` keeps
    /// the noise level and seed the mock adds.
    pub fn from_sensor(
        start_s: f64,
        width_s: f64,
        energy_per_bin: &[f64],
        sensor: &crate::sensor::Sensor,
        model: SignalModel,
    ) -> Result<Self, crate::sensor::SensorError> {
        // Room after the light for the filter's decay (a few time constants per section).
        let tail = match &sensor.readout {
            crate::sensor::Readout::Scope { lowpass, .. } => {
                10.0 * lowpass.section_tau_s() * lowpass.order.max(1) as f64
            }
            _ => 0.0,
        };
        let pad = ((tail / width_s).ceil() as usize).min(crate::sensor::pipeline::MAX_SIGNAL_BINS);
        let mut bins = energy_per_bin.to_vec();
        bins.resize(energy_per_bin.len() + pad, 0.0);
        let grid = crate::sensor::BinGrid::new(start_s, width_s, bins.len());
        let (extended, volts) = sensor.scope_input_volts(&bins, &grid)?;
        Ok(AnalogSignal {
            // Values are at bin ends: the first one belongs to the end of the first bin.
            start_s: extended.start_s + extended.width_s,
            step_s: extended.width_s,
            volts,
            model,
        })
    }

    /// The noiseless voltage at `t_s`, linearly interpolated.
    pub fn at(&self, t_s: f64) -> f64 {
        let x = (t_s - self.start_s) / self.step_s;
        // Before the grid, or not a number at all.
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

    /// One acquisition of `points` samples from `t0_s` every `dt_s`: the signal (if `lit`, else
    /// only noise) with noise for shot `shot`, averaged over `averages` acquisitions.
    pub fn acquire(
        &self,
        t0_s: f64,
        dt_s: f64,
        points: usize,
        shot: u64,
        averages: u32,
        lit: bool,
    ) -> Vec<f64> {
        let sigma = self.model.noise_v_rms / f64::from(averages.max(1)).sqrt();
        (0..points)
            .map(|i| {
                let clean = if lit {
                    self.at(t0_s + i as f64 * dt_s)
                } else {
                    0.0
                };
                clean + sigma * gaussian(self.model.seed, shot, i as u64)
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
        let model = SignalModel {
            noise_v_rms: 0.0,
            ..SignalModel::default()
        };
        let mut bins = vec![0.0; 100];
        bins[50] = 1e-2;
        let s = AnalogSignal::from_tprf(0.0, 1e-11, &bins, model);
        // Area under volts (V s) = energy * pulse energy * area * responsivity * gain: the pulse
        // and the filter both keep area; the padding holds the tails.
        let area: f64 = s.volts.iter().sum::<f64>() * s.step_s;
        let expected = 1e-2 * 1e-6 * 1e-6 * 0.5 * 1e4;
        assert!((area / expected - 1.0).abs() < 1e-3, "{area} vs {expected}");
        // The filter delays the peak, never advances it.
        let peak = (0..s.volts.len())
            .max_by(|&a, &b| s.volts[a].total_cmp(&s.volts[b]))
            .unwrap();
        assert!(s.start_s + peak as f64 * s.step_s >= 50.0 * 1e-11);
        assert_eq!(s.at(-1.0), 0.0);
        assert_eq!(s.at(1.0), 0.0);
    }

    #[test]
    fn through_the_scope_photodiode_preset_a_bin_keeps_its_charge() {
        let loaded = crate::sensor::load_sensor("scope-photodiode").expect("built-in preset");
        let sensor = &loaded.sensor;
        let mut bins = vec![0.0; 200];
        bins[50] = 1e-2;
        let model = SignalModel {
            noise_v_rms: 0.0,
            ..SignalModel::default()
        };
        let s = AnalogSignal::from_sensor(0.0, 1e-10, &bins, sensor, model).expect("scope readout");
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
        let area: f64 = s.volts.iter().sum::<f64>() * s.step_s;
        assert!((area / expected - 1.0).abs() < 1e-3, "{area} vs {expected}");
        // The pulse is centred 2 ns after the bin (5 ns): nothing long before it, next to
        // nothing (its Gaussian flank) just before it, the peak after it.
        let peak = s.volts.iter().copied().fold(0.0, f64::max);
        assert_eq!(s.at(1e-9), 0.0);
        assert!(s.at(4.5e-9) < 1e-9 * peak);
        assert!(s.at(7.5e-9) > 0.1 * peak);
    }

    #[test]
    fn noise_is_seeded_and_averaging_shrinks_it() {
        let s = AnalogSignal::from_tprf(0.0, 1e-11, &[0.0; 4], SignalModel::default());
        let a = s.acquire(0.0, 1e-9, 20_000, 3, 1, true);
        assert_eq!(a, s.acquire(0.0, 1e-9, 20_000, 3, 1, true));
        assert_ne!(a, s.acquire(0.0, 1e-9, 20_000, 4, 1, true));
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        assert!((rms(&a) / 2e-3 - 1.0).abs() < 0.03);
        let b = s.acquire(0.0, 1e-9, 20_000, 3, 16, true);
        assert!((rms(&b) / 0.5e-3 - 1.0).abs() < 0.03);
    }
}
