//! The sensor pipeline: TPRF -> pulse convolution -> photo-electrons -> readout (histogram,
//! gates, CW, sampled envelope or an analog scope) -> noise -> [`Measurement`].

use super::SensorError;
use super::analog::{Adc, LowPass};
use super::convolve::convolve;
use super::cw::CwDemodulation;
use super::light::LightEnvelope;
use super::measurement::{Channels, Measurement};
use super::photons::photon_energy_j;
use super::sensitivity::Sensitivity;
use super::spad::{add_afterpulses, pile_up};
use crate::random::{SampleRng, poisson, standard_normal};
use crate::tprf::{TimeAxis, Tprf};

/// Elementary charge, coulombs (exact by the SI definition).
pub const ELEMENTARY_CHARGE_C: f64 = 1.602_176_634e-19;

/// Most bins the pulse-lengthened signal of one pixel may span (8 bytes each, a few copies).
pub const MAX_SIGNAL_BINS: usize = 20_000_000;

/// How the light reaching the sensor becomes numbers.
#[derive(Debug, Clone, PartialEq)]
pub enum Readout {
    /// Photon counting into uniform bins (TCSPC, a dToF sensor such as the TMF8820).
    Histogram {
        start_s: f64,
        bin_width_s: f64,
        bins: usize,
        /// Where a zero-length path lands, bins, per pixel (empty: 0 for every pixel): the
        /// sensor's zero-distance calibration.
        zero_offset_bins: Vec<f64>,
        /// First-photon pile-up over the frame's cycles (a TDC that stops at the first photon).
        pile_up: bool,
        afterpulse_probability: f64,
        afterpulse_tau_s: f64,
    },
    /// Named sensitivity envelopes (gates, a sampled envelope), one value each, electrons.
    Envelopes {
        names: Vec<String>,
        envelopes: Vec<Sensitivity>,
    },
    /// A CW camera: N phase-stepped samples, electrons, plus the phase and depth it reports.
    Cw(CwDemodulation),
    /// A photodiode into an oscilloscope: transimpedance, low-pass, sampling and ADC, volts.
    Scope {
        start_s: f64,
        sample_interval_s: f64,
        samples: usize,
        transimpedance_ohm: f64,
        lowpass: LowPass,
        adc: Adc,
    },
}

/// Noise switches and the seed.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSettings {
    /// Poisson shot noise on every photo-electron count.
    pub shot: bool,
    /// Additive Gaussian noise, standard deviation in the output unit, per shot.
    pub awgn: f64,
    /// Shots averaged into one measurement.
    pub shots: u64,
    pub seed: u64,
}

/// A whole sensor: emitter, optics, detector, readout and noise.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    pub description: String,
    pub light: LightEnvelope,
    /// Detector timing jitter, as a second envelope the signal is convolved with.
    pub jitter: Option<LightEnvelope>,
    /// Energy of one pulse (one cycle), joules; TPRF values are per joule emitted.
    pub pulse_energy_j: f64,
    pub wavelength_m: f64,
    pub quantum_efficiency: f64,
    /// Collecting area that turns the TPRF's J m^-2 into joules.
    pub aperture_m2: f64,
    /// Pulses (laser or modulation cycles) summed into one frame.
    pub cycles: f64,
    /// Ambient light detected, photo-electrons per second (before the sensitivity).
    pub ambient_electrons_per_s: f64,
    pub dark_counts_per_s: f64,
    pub readout: Readout,
    pub noise: NoiseSettings,
}

impl Sensor {
    /// Photo-electrons per cycle from one TPRF bin value (J m^-2 per J emitted).
    pub fn electrons_per_value(&self) -> f64 {
        self.pulse_energy_j * self.aperture_m2 * self.quantum_efficiency
            / photon_energy_j(self.wavelength_m)
    }

    /// Background electrons per second (ambient plus dark).
    fn background_per_s(&self) -> f64 {
        self.ambient_electrons_per_s + self.dark_counts_per_s
    }

    /// `grid` extended by whole bins to hold everything `env` can delay into it (at most 10^8 bins).
    fn extended(grid: &TimeAxis, env: &LightEnvelope) -> TimeAxis {
        let (lo, hi) = env.support_s();
        let before = (-(lo.min(0.0)) / grid.width_s()).ceil().min(1e8);
        let after = (hi.max(0.0) / grid.width_s()).ceil().min(1e8);
        TimeAxis::from_seconds(
            grid.start_s() - before * grid.width_s(),
            grid.width_s(),
            grid.count + before as usize + after as usize + 1,
        )
    }

    /// The pulse (and jitter) applied to one pixel's bins, onto `out` grid.
    fn arriving(&self, bins: &[f64], grid: &TimeAxis, out: &TimeAxis) -> Vec<f64> {
        match &self.jitter {
            None => convolve(bins, grid, &self.light, out),
            Some(jitter) => {
                let middle = Self::extended(grid, &self.light);
                let on_middle = convolve(bins, grid, &self.light, &middle);
                convolve(&on_middle, &middle, jitter, out)
            }
        }
    }

    /// The pulse (and jitter) on the input's bins, extended so no delayed light is cut off.
    fn arriving_extended(&self, bins: &[f64], grid: &TimeAxis) -> (Vec<f64>, TimeAxis) {
        let mut out = Self::extended(grid, &self.light);
        if let Some(jitter) = &self.jitter {
            out = Self::extended(&out, jitter);
        }
        (self.arriving(bins, grid, &out), out)
    }

    /// The noiseless voltage a scope readout's photodiode, load and low-pass make from one
    /// pixel's bins on `grid` (J m^-2 per J emitted), before sampling, ADC and noise: the values
    /// at the end of each bin of the returned grid (the input grid extended by the pulse). A mock
    /// oscilloscope samples this on its own settings. Only for `Readout::Scope`.
    pub fn scope_input_volts(
        &self,
        bins: &[f64],
        grid: &TimeAxis,
    ) -> Result<(TimeAxis, Vec<f64>), SensorError> {
        let Readout::Scope {
            transimpedance_ohm,
            lowpass,
            ..
        } = &self.readout
        else {
            return Err(SensorError::invalid(
                "readout",
                "an analog voltage exists only for a scope readout".to_string(),
            ));
        };
        let scale = self.electrons_per_value() * self.cycles;
        let electrons: Vec<f64> = bins.iter().map(|v| v * scale).collect();
        let (arrived, extended) = self.arriving_extended(&electrons, grid);
        if extended.count > MAX_SIGNAL_BINS {
            return Err(SensorError::invalid(
                "light",
                format!(
                    "the signal would span {} bins, more than {MAX_SIGNAL_BINS}",
                    extended.count
                ),
            ));
        }
        let w = extended.width_s();
        let volts_per_electron_bin = ELEMENTARY_CHARGE_C / w * transimpedance_ohm;
        let dc_v = self.background_per_s() * ELEMENTARY_CHARGE_C * transimpedance_ohm;
        let input: Vec<f64> = arrived.iter().map(|e| e * volts_per_electron_bin).collect();
        let volts = lowpass
            .filter_bin_ends(&input, w)
            .into_iter()
            .map(|v| v + dc_v)
            .collect();
        Ok((extended, volts))
    }

    /// Sense the total of every pixel of `tprf`.
    pub fn sense(&self, tprf: &Tprf) -> Result<Measurement, SensorError> {
        let grid = tprf.axis.in_seconds();
        let pixels: Vec<&[f64]> = (0..tprf.pixels.count())
            .map(|p| tprf.pixel_total(p))
            .collect();
        self.sense_bins(&pixels, &grid, tprf.pixels.kind)
    }

    /// Sense per-pixel bins given on `grid` (energy per bin, J m^-2 per J emitted).
    pub fn sense_bins(
        &self,
        pixels: &[&[f64]],
        grid: &TimeAxis,
        pixel_kind: &str,
    ) -> Result<Measurement, SensorError> {
        // The pulse and jitter lengthen the signal; refuse what would not fit in memory rather
        // than abort on allocation (a 1 s pulse on 1 ps bins).
        let mut reach = Self::extended(grid, &self.light);
        if let Some(jitter) = &self.jitter {
            reach = Self::extended(&reach, jitter);
        }
        if reach.count > MAX_SIGNAL_BINS {
            return Err(SensorError::invalid(
                "light",
                format!(
                    "the pulse (and jitter) spread the signal over {} bins of {:.3e} s, more than {MAX_SIGNAL_BINS}; use coarser TPRF bins or a shorter pulse",
                    reach.count,
                    grid.width_s()
                ),
            ));
        }
        let scale = self.electrons_per_value() * self.cycles;
        let mut values = Vec::with_capacity(pixels.len());
        let mut expected = Vec::with_capacity(pixels.len());
        let mut cw_estimates = Vec::new();
        if let Readout::Histogram {
            zero_offset_bins, ..
        } = &self.readout
        {
            if !zero_offset_bins.is_empty() && zero_offset_bins.len() != pixels.len() {
                return Err(SensorError::PixelCount {
                    got: pixels.len(),
                    expected: zero_offset_bins.len(),
                    what: "one zero offset per zone in the histogram readout".into(),
                });
            }
        }
        for (p, bins) in pixels.iter().enumerate() {
            let electrons: Vec<f64> = bins.iter().map(|v| v * scale).collect();
            let (mean, noisy) = self.read_pixel(p, &electrons, grid);
            if let Readout::Cw(cw) = &self.readout {
                cw_estimates.push(cw.estimate(&noisy));
            }
            values.push(noisy);
            expected.push(mean);
        }
        let (channels, unit) = self.channels();
        Ok(Measurement {
            channels,
            unit,
            values,
            expected,
            cw: matches!(self.readout, Readout::Cw(_)).then_some(cw_estimates),
            pixel_kind: pixel_kind.to_string(),
        })
    }

    fn channels(&self) -> (Channels, &'static str) {
        match &self.readout {
            Readout::Histogram {
                start_s,
                bin_width_s,
                ..
            } => (
                Channels::Timed {
                    start_s: *start_s,
                    width_s: *bin_width_s,
                },
                "counts",
            ),
            Readout::Envelopes { names, .. } => (Channels::Named(names.clone()), "electrons"),
            Readout::Cw(cw) => (
                Channels::Named(
                    (0..cw.phase_steps)
                        .map(|k| format!("phase_{}deg", 360 * k / cw.phase_steps))
                        .collect(),
                ),
                "electrons",
            ),
            Readout::Scope {
                start_s,
                sample_interval_s,
                ..
            } => (
                Channels::Timed {
                    start_s: *start_s,
                    width_s: *sample_interval_s,
                },
                "V",
            ),
        }
    }

    /// One pixel: the expected values and one noisy realisation averaged over the shots.
    fn read_pixel(&self, pixel: usize, electrons: &[f64], grid: &TimeAxis) -> (Vec<f64>, Vec<f64>) {
        let shots = self.noise.shots.max(1);
        let background = self.background_per_s() * self.cycles;
        match &self.readout {
            Readout::Histogram {
                start_s,
                bin_width_s,
                bins,
                zero_offset_bins,
                pile_up: piles,
                afterpulse_probability,
                afterpulse_tau_s,
            } => {
                let offset = zero_offset_bins.get(pixel).copied().unwrap_or(0.0);
                // A zero-length path lands `offset` bins into the histogram: shift the grid.
                let out =
                    TimeAxis::from_seconds(start_s - offset * bin_width_s, *bin_width_s, *bins);
                let mut mean = self.arriving(electrons, grid, &out);
                for m in &mut mean {
                    *m += background * bin_width_s;
                }
                if *piles {
                    mean = pile_up(&mean, self.cycles);
                }
                mean = add_afterpulses(
                    &mean,
                    *afterpulse_probability,
                    afterpulse_tau_s / bin_width_s,
                );
                let noisy = self.average_noisy(pixel, &mean, shots, |v, rng| {
                    let counted = if self.noise.shot { poisson(rng, v) } else { v };
                    counted + self.noise.awgn * standard_normal(rng)
                });
                (mean, noisy)
            }
            Readout::Envelopes { envelopes, .. } => {
                let (arrived, on) = self.arriving_extended(electrons, grid);
                let mean: Vec<f64> = envelopes
                    .iter()
                    .map(|s| self.envelope_value(s, &arrived, &on, background))
                    .collect();
                let noisy = self.average_noisy(pixel, &mean, shots, |v, rng| {
                    let counted = if self.noise.shot { poisson(rng, v) } else { v };
                    counted + self.noise.awgn * standard_normal(rng)
                });
                (mean, noisy)
            }
            Readout::Cw(cw) => {
                let (arrived, on) = self.arriving_extended(electrons, grid);
                let mean: Vec<f64> = (0..cw.phase_steps)
                    .map(|k| self.envelope_value(&cw.step(k), &arrived, &on, background))
                    .collect();
                let noisy = self.average_noisy(pixel, &mean, shots, |v, rng| {
                    let counted = if self.noise.shot { poisson(rng, v) } else { v };
                    counted + self.noise.awgn * standard_normal(rng)
                });
                (mean, noisy)
            }
            Readout::Scope {
                start_s,
                sample_interval_s,
                samples,
                transimpedance_ohm,
                lowpass,
                adc,
            } => self.read_scope(
                pixel,
                electrons,
                grid,
                (*start_s, *sample_interval_s, *samples),
                *transimpedance_ohm,
                lowpass,
                adc,
            ),
        }
    }

    /// Signal through one envelope plus the background it collects over the window.
    fn envelope_value(
        &self,
        s: &Sensitivity,
        arrived: &[f64],
        grid: &TimeAxis,
        background: f64,
    ) -> f64 {
        let open_s = s.antiderivative(grid.end_s()) - s.antiderivative(grid.start_s());
        s.integrate(arrived, grid) + background * open_s
    }

    /// Average `shots` noisy draws of every value; each draw keyed by (seed, pixel, shot, index).
    fn average_noisy(
        &self,
        pixel: usize,
        mean: &[f64],
        shots: u64,
        draw: impl Fn(f64, &mut SampleRng) -> f64,
    ) -> Vec<f64> {
        let n = mean.len() as u64;
        let mut sum = vec![0.0; mean.len()];
        for shot in 0..shots {
            for (i, (m, s)) in mean.iter().zip(&mut sum).enumerate() {
                let mut rng = SampleRng::new(self.noise.seed, pixel as u64, shot * n + i as u64);
                *s += draw(*m, &mut rng);
            }
        }
        sum.iter().map(|s| s / shots as f64).collect()
    }

    #[allow(clippy::too_many_arguments)]
    fn read_scope(
        &self,
        pixel: usize,
        electrons: &[f64],
        grid: &TimeAxis,
        (start_s, interval_s, samples): (f64, f64, usize),
        transimpedance_ohm: f64,
        lowpass: &LowPass,
        adc: &Adc,
    ) -> (Vec<f64>, Vec<f64>) {
        let shots = self.noise.shots.max(1);
        let (arrived, extended) = self.arriving_extended(electrons, grid);
        let grid = &extended;
        let w = grid.width_s();
        // Bin-average photocurrent times the load gives volts; ambient light is a DC offset.
        let volts_per_electron_bin = ELEMENTARY_CHARGE_C / w * transimpedance_ohm;
        let dc_v = self.background_per_s() * ELEMENTARY_CHARGE_C * transimpedance_ohm;
        let sample_at = |filtered: &[f64]| -> Vec<f64> {
            (0..samples)
                .map(|k| {
                    let t = start_s + interval_s * k as f64;
                    // Filtered values are exact at bin ends; interpolate linearly between them.
                    let x = (t - grid.start_s()) / w - 1.0;
                    let v = if x.is_nan() || x < 0.0 {
                        if x >= -1.0 {
                            filtered.first().copied().unwrap_or(0.0) * (x + 1.0)
                        } else {
                            0.0
                        }
                    } else {
                        let i = x.floor() as usize;
                        let f = x - i as f64;
                        let a = filtered
                            .get(i)
                            .copied()
                            .unwrap_or_else(|| filtered.last().copied().unwrap_or(0.0));
                        let b = filtered.get(i + 1).copied().unwrap_or(a);
                        a + f * (b - a)
                    };
                    v + dc_v
                })
                .collect()
        };
        let mean_in: Vec<f64> = arrived.iter().map(|e| e * volts_per_electron_bin).collect();
        let expected = sample_at(&lowpass.filter_bin_ends(&mean_in, w));
        let mut sum = vec![0.0; samples];
        for shot in 0..shots {
            let input: Vec<f64> = if self.noise.shot {
                arrived
                    .iter()
                    .enumerate()
                    .map(|(i, e)| {
                        let mut rng =
                            SampleRng::new(self.noise.seed, pixel as u64, (shot << 40) | i as u64);
                        poisson(&mut rng, *e) * volts_per_electron_bin
                    })
                    .collect()
            } else {
                mean_in.clone()
            };
            let volts = sample_at(&lowpass.filter_bin_ends(&input, w));
            for (k, (v, s)) in volts.iter().zip(&mut sum).enumerate() {
                let mut rng = SampleRng::new(
                    self.noise.seed ^ 0x5c09e,
                    pixel as u64,
                    (shot << 40) | k as u64,
                );
                let noisy = v + self.noise.awgn * standard_normal(&mut rng);
                *s += adc.volts(adc.code(noisy));
            }
        }
        let values = sum.iter().map(|s| s / shots as f64).collect();
        (expected, values)
    }
}
