//! A sweep of histogram records from one sensor unit fitted at once: the parameters that belong
//! to the unit (bin width, one zero offset per channel, and optionally a time scale per channel,
//! a fitted pulse shape and the cycle count of a first-photon pile-up) fitted once across the
//! records, and per record and channel only a gain and a floor, by maximum likelihood under
//! Poisson noise.
//!
//! Model of channel c of record r, bin i (times in sensor bins): the rendered TPRF, its times
//! multiplied by the channel's scale s_c, divided by the bin width w and moved by the channel's
//! offset o_c, convolved with the response (the record's own light envelope given on the bin
//! scale, e.g. its reference histogram, or one fitted [`PulseShape`] for the sweep) and
//! integrated over bin i: t_i; then lambda_i = g t_i + b and, with pile-up, the first-photon
//! expectation over C cycles, m_i = C (1 - e^(-lambda_i / C)) e^(-sum_(j<i) lambda_j / C).
//!
//! The global parameters are found by Levenberg-Marquardt on the profile likelihood (gain and
//! floor maximised out for each channel by Fisher scoring), with the Fisher information of the
//! globals after profiling (the Schur complement of each channel's gain-floor block); their
//! covariance is its inverse, and also that times the deviance per degree of freedom (the
//! quasi-likelihood scale) when the model misfits beyond Poisson noise. Nothing here knows which
//! sensor the records came from.

use super::metrics::{earth_movers_distance, pearson, sub_bin_peak};
use super::report::ChannelMetrics;
use crate::sensor::light::{FWHM_PER_SIGMA, LightEnvelope, SampledEnvelope};
use crate::tprf::TimeAxis;
use crate::units::SPEED_OF_LIGHT_M_PER_S;
use rayon::prelude::*;

/// One channel (a zone) of one record: its rendered TPRF on the record's grid and its counts.
#[derive(Debug, Clone)]
pub struct SweepChannel {
    pub tprf: Vec<f64>,
    pub measured: Vec<f64>,
}

/// One record of the sweep.
#[derive(Debug, Clone)]
pub struct SweepRecord {
    pub label: String,
    /// The swept parameter's value at this record (e.g. a distance).
    pub value: f64,
    /// The TPRF's time axis (seconds), shared by the record's channels.
    pub grid: TimeAxis,
    pub channels: Vec<SweepChannel>,
    /// The record's own light envelope on the bin scale (its times in sensor bins, 0 at the
    /// instant a zero-length path would put at the channel's offset: a reference histogram is
    /// sampled at the sensor's own bins whatever their width in seconds). Used when the
    /// response is [`Response::Reference`].
    pub light: SampledEnvelope,
    /// Per channel, the shift of its arrivals (seconds) per unit of each geometry parameter
    /// the sweep fits (e.g. directions of a sensor's mounting on a robot arm, linearised at the
    /// pose the record was rendered at); empty when none are fitted.
    pub geometry: Vec<Vec<f64>>,
}

/// What the fit varies and where it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSettings {
    pub bin_width_s: f64,
    /// One starting offset per channel, bins.
    pub offsets_bins: Vec<f64>,
    /// Fit a first-photon pile-up over this many cycles per frame (the start; None: no pile-up).
    pub cycles: Option<f64>,
    /// The system response the TPRF is convolved with.
    pub response: Response,
    /// Fit a time scale per channel (its arrivals times a factor near 1: the channel's effective
    /// obliquity when its real field of view differs from the simulated one), relative to this
    /// channel, whose scale stays 1 (the bin width is the scale of that channel).
    pub scale_relative_to: Option<usize>,
    /// Signal bins a Pearson r is taken over: where the fitted signal (model minus floor) is at
    /// least this fraction of its peak, the run of bins around the peak.
    pub return_fraction: f64,
    pub max_iterations: usize,
    /// Before the fit, each channel's offset is scanned over the starting offset plus this range
    /// (bins, in quarter-bin steps) on every `scan_stride`-th record, for the likelihood's basin.
    pub offset_scan_bins: (f64, f64),
    pub scan_stride: usize,
    /// Geometry parameters fitted once across the sweep, each moving every record's channels
    /// by [`SweepRecord::geometry`] per unit (starting at 0: the pose the records were rendered
    /// at).
    pub geometry_parameters: usize,
}

/// Step of the offsets' starting scan, bins.
const SCAN_STEP_BINS: f64 = 0.25;

/// Each channel's offset with the best summed likelihood over `records` on a grid around its
/// start, the other globals held at their starts.
fn scan_offsets(
    records: &[&SweepRecord],
    g: &Globals,
    layout: &Layout,
    (lo, hi): (f64, f64),
    bins: usize,
) -> Option<Vec<f64>> {
    let responses = responses(g, layout, bins, false)?;
    let steps = ((hi - lo) / SCAN_STEP_BINS).round().max(0.0) as usize;
    let best: Vec<f64> = (0..layout.channels)
        .into_par_iter()
        .map(|c| {
            let mut best = (f64::INFINITY, g.offsets_bins[c]);
            for k in 0..=steps {
                let o = g.offsets_bins[c] + lo + k as f64 * SCAN_STEP_BINS;
                let mut trial = g.clone();
                trial.offsets_bins[c] = o;
                let value: f64 = records
                    .iter()
                    .map(|r| channel_term(r, c, &trial, layout, &responses, bins, false).nll)
                    .sum();
                if value < best.0 {
                    best = (value, o);
                }
            }
            best.1
        })
        .collect();
    Some(best)
}

/// The unit's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Globals {
    pub bin_width_s: f64,
    pub offsets_bins: Vec<f64>,
    /// Per channel, the factor its simulated arrival times are multiplied by (all 1 unless
    /// fitted), and the channel held at 1.
    pub time_scales: Vec<f64>,
    pub scale_relative_to: Option<usize>,
    pub cycles: Option<f64>,
    pub response: Response,
    /// The geometry parameters (see [`SweepSettings::geometry_parameters`]).
    pub geometry: Vec<f64>,
}

impl Globals {
    /// Channel `c` of `record`'s arrival shift (seconds) the geometry parameters make.
    fn geometry_shift_s(&self, record: &SweepRecord, c: usize) -> f64 {
        match record.geometry.get(c) {
            Some(per_unit) => per_unit
                .iter()
                .zip(&self.geometry)
                .map(|(j, p)| j * p)
                .sum(),
            None => 0.0,
        }
    }
}

/// The system response (laser pulse, detector jitter, electronics) on the bin scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Response {
    /// Each record's own light envelope ([`SweepRecord::light`]), nothing fitted.
    Reference,
    /// One shape for the whole sweep, fitted (the value is the start, then the estimate).
    Parametric(PulseShape),
}

/// A Gaussian (standard deviation `sigma_bins`) convolved with a mixture of two one-sided
/// exponentials: a fast one (`tau_fast_bins`) carrying `1 - slow_fraction` of the energy and a
/// slow tail (`tau_slow_bins`) carrying `slow_fraction`. Its centre is not a parameter: the
/// channels' offsets carry it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PulseShape {
    pub sigma_bins: f64,
    pub tau_fast_bins: f64,
    pub tau_slow_bins: f64,
    pub slow_fraction: f64,
}

/// Parameters of a [`PulseShape`] in the fit.
const SHAPE_PARAMETERS: usize = 4;

/// Samples per bin of a tabulated parametric response (a 1/16-bin step, ~6 ps on a TMF8820).
pub const RESPONSE_SAMPLES_PER_BIN: usize = 16;

impl PulseShape {
    /// The shape's energy fraction before `t` bins.
    pub fn cdf(&self, t: f64) -> f64 {
        let part = |tau: f64| {
            LightEnvelope::ExpGaussian {
                center_s: 0.0,
                fwhm_s: self.sigma_bins * FWHM_PER_SIGMA,
                tau_s: tau,
            }
            .cdf(t)
        };
        (1.0 - self.slow_fraction) * part(self.tau_fast_bins)
            + self.slow_fraction * part(self.tau_slow_bins)
    }

    /// Tabulated over `bins` bins from 8 sigma before its centre, `RESPONSE_SAMPLES_PER_BIN` per
    /// bin (what is left beyond is dropped; the histogram cannot see it).
    pub fn tabulated(&self, bins: usize) -> Option<SampledEnvelope> {
        let h = 1.0 / RESPONSE_SAMPLES_PER_BIN as f64;
        let start = (-8.0 * self.sigma_bins / h).floor() * h;
        let n = bins * RESPONSE_SAMPLES_PER_BIN;
        let mut prev = self.cdf(start);
        let mass: Vec<f64> = (1..=n)
            .map(|k| {
                let next = self.cdf(start + k as f64 * h);
                let m = (next - prev).max(0.0);
                prev = next;
                m
            })
            .collect();
        SampledEnvelope::new(start, h, &mass).ok()
    }

    /// Parameters for the fit: logarithms of the three scales, the logit of the fraction.
    fn to_vector(self) -> [f64; SHAPE_PARAMETERS] {
        let f = self.slow_fraction.clamp(1e-12, 1.0 - 1e-12);
        [
            self.sigma_bins.ln(),
            self.tau_fast_bins.ln(),
            self.tau_slow_bins.ln(),
            (f / (1.0 - f)).ln(),
        ]
    }

    fn from_vector(v: &[f64]) -> Self {
        PulseShape {
            sigma_bins: v[0].exp(),
            tau_fast_bins: v[1].exp(),
            tau_slow_bins: v[2].exp(),
            slow_fraction: 1.0 / (1.0 + (-v[3]).exp()),
        }
    }
}

/// The global fit: the parameters, their covariance (order: bin width in s, offsets in bins,
/// the channels' time scales when fitted, the response's parameters when fitted, then ln cycles when fitted), and how well the model explains the fitted records.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepFit {
    pub globals: Globals,
    /// Inverse Fisher information of the globals, gain and floor of every channel profiled out.
    pub covariance: Vec<Vec<f64>>,
    /// Total Poisson deviance over the fitted records, and its degrees of freedom.
    pub deviance: f64,
    pub dof: usize,
    pub iterations: usize,
    pub records: usize,
    pub warnings: Vec<String>,
}

impl SweepFit {
    /// Names and units of the globals in covariance order, channels named "channel 0", ...
    pub fn parameter_names(&self) -> Vec<(String, &'static str)> {
        self.parameter_names_with(|c| format!("channel {c}"))
    }

    /// The same with each channel named by `channel` (e.g. "zone 1" for channel 0).
    pub fn parameter_names_with(
        &self,
        channel: impl Fn(usize) -> String,
    ) -> Vec<(String, &'static str)> {
        let mut names = vec![("bin width".to_string(), "s")];
        for c in 0..self.globals.offsets_bins.len() {
            names.push((format!("offset, {}", channel(c)), "bins"));
        }
        if let Some(reference) = self.globals.scale_relative_to {
            for c in (0..self.globals.offsets_bins.len()).filter(|&c| c != reference) {
                names.push((
                    format!("time scale, {} / {}", channel(c), channel(reference)),
                    "",
                ));
            }
        }
        if let Response::Parametric(_) = self.globals.response {
            for n in [
                "ln sigma",
                "ln tau fast",
                "ln tau slow",
                "logit slow fraction",
            ] {
                names.push((format!("response {n}"), ""));
            }
        }
        if self.globals.cycles.is_some() {
            names.push(("ln cycles".to_string(), ""));
        }
        for k in 0..self.globals.geometry.len() {
            names.push((format!("geometry parameter {}", k + 1), ""));
        }
        names
    }

    /// Values in covariance order.
    pub fn parameter_values(&self) -> Vec<f64> {
        let mut v = vec![self.globals.bin_width_s];
        v.extend(&self.globals.offsets_bins);
        if let Some(reference) = self.globals.scale_relative_to {
            v.extend(
                (0..self.globals.offsets_bins.len())
                    .filter(|&c| c != reference)
                    .map(|c| self.globals.time_scales[c]),
            );
        }
        if let Response::Parametric(shape) = self.globals.response {
            v.extend(shape.to_vector());
        }
        if let Some(c) = self.globals.cycles {
            v.push(c.ln());
        }
        v.extend(&self.globals.geometry);
        v
    }

    /// Standard errors from the curvature alone (Poisson noise the only scatter).
    pub fn std_errors(&self) -> Vec<f64> {
        (0..self.covariance.len())
            .map(|k| self.covariance[k][k].max(0.0).sqrt())
            .collect()
    }

    /// Standard errors scaled by sqrt(deviance / dof) when that exceeds 1: what the scatter the
    /// model does not explain makes of them (the quasi-likelihood estimate).
    pub fn scaled_std_errors(&self) -> Vec<f64> {
        let scale = (self.deviance / self.dof.max(1) as f64).max(1.0).sqrt();
        self.std_errors().iter().map(|e| e * scale).collect()
    }
}

/// One channel of one record scored under fixed globals.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelScore {
    pub record: usize,
    pub channel: usize,
    pub gain: f64,
    pub floor: f64,
    /// Standard errors of gain and floor (Fisher information of this channel).
    pub gain_floor_std_errors: [f64; 2],
    /// The fitted model on the measured bins.
    pub model: Vec<f64>,
    /// Bins the Pearson r is taken over (the return, see [`SweepSettings::return_fraction`]).
    pub return_bins: std::ops::Range<usize>,
    pub metrics: ChannelMetrics,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("the sweep has no records to fit")]
    Empty,
    #[error("record {record} ({label}): {problem}")]
    Record {
        record: usize,
        label: String,
        problem: String,
    },
    #[error("settings: {0}")]
    Settings(String),
}

/// Smallest expectation a bin may take (keeps the logarithm finite where the model is 0).
const MIN_EXPECTATION: f64 = 1e-9;

/// Finite-difference steps: bin width (relative), offsets (bins), and the logarithmic (or logit)
/// parameters of the response and the cycle count.
const WIDTH_STEP: f64 = 1e-5;
const OFFSET_STEP: f64 = 1e-3;
const LN_CYCLES_STEP: f64 = 1e-3;

fn check(records: &[&SweepRecord], settings: &SweepSettings) -> Result<usize, SweepError> {
    let first = records.first().ok_or(SweepError::Empty)?;
    let channels = settings.offsets_bins.len();
    if let Some(c) = settings.scale_relative_to
        && c >= channels
    {
        return Err(SweepError::Settings(format!(
            "time scales relative to channel {c}, but there are {channels} channels"
        )));
    }
    if !(settings.bin_width_s.is_finite() && settings.bin_width_s > 0.0) {
        return Err(SweepError::Settings(format!(
            "the starting bin width {} s is not a positive number",
            settings.bin_width_s
        )));
    }
    if let Some(c) = settings.cycles
        && !(c.is_finite() && c > 0.0)
    {
        return Err(SweepError::Settings(format!(
            "the starting cycle count {c} is not positive"
        )));
    }
    let bins = first.channels.first().map_or(0, |c| c.measured.len());
    for (record, r) in records.iter().enumerate() {
        let bad = |problem: String| SweepError::Record {
            record,
            label: r.label.clone(),
            problem,
        };
        if r.channels.len() != channels {
            return Err(bad(format!(
                "{} channels, but {channels} starting offsets",
                r.channels.len()
            )));
        }
        for (c, ch) in r.channels.iter().enumerate() {
            if ch.measured.len() != bins || bins < 4 {
                return Err(bad(format!(
                    "channel {c} has {} bins, not {bins} as the first record (and at least 4)",
                    ch.measured.len()
                )));
            }
            if ch.tprf.len() != r.grid.count {
                return Err(bad(format!(
                    "channel {c}'s TPRF has {} bins, its grid {}",
                    ch.tprf.len(),
                    r.grid.count
                )));
            }
            if let Some((i, v)) = ch
                .measured
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
            {
                return Err(bad(format!(
                    "channel {c} bin {i}: count {v} is not a finite count >= 0"
                )));
            }
            if let Some((i, v)) = ch.tprf.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(bad(format!("channel {c} TPRF bin {i}: {v} is not finite")));
            }
            if ch.tprf.iter().all(|&v| v == 0.0) {
                return Err(bad(format!(
                    "channel {c}'s TPRF is zero everywhere: nothing to fit"
                )));
            }
        }
    }
    Ok(bins)
}

/// The template t of one channel (before gain, floor and pile-up) on `bins` sensor bins, through
/// the response `env` (on the bin scale). Each TPRF bin is taken as its energy at its centre:
/// a bin of the fine path grid is a few hundredths of a sensor bin, so this changes the curve's
/// variance by (width)^2 / 12, a few 1e-4 bins^2 against the pulse's ~0.5, and keeps its mean.
/// Bin i receives E (F(i + 1 - u) - F(i - u)) from energy E arriving at u bins, F the response's
/// CDF, which a sampled response gives exactly and in O(1).
fn template(
    record: &SweepRecord,
    channel: usize,
    (bin_width_s, offset_bins, scale, shift_s): (f64, f64, f64, f64),
    env: &SampledEnvelope,
    bins: usize,
) -> Vec<f64> {
    let grid = &record.grid;
    let mut out = vec![0.0; bins];
    let (lo, hi) = (
        env.start_s,
        env.start_s + env.width_s * env.mass.len() as f64,
    );
    for (k, &energy) in record.channels[channel].tprf.iter().enumerate() {
        if energy == 0.0 {
            continue;
        }
        let u = scale * (grid.centre_s(k) + shift_s) / bin_width_s + offset_bins;
        // Edges j with F(j - u) strictly between 0 and 1 lie in (u + lo, u + hi); outside them
        // the differences vanish or the energy is past the window.
        let first = (u + lo).floor().max(0.0);
        if first >= bins as f64 {
            continue;
        }
        let first = first as usize;
        let last = ((u + hi).ceil().max(0.0) as usize).min(bins);
        let mut prev = env.cdf(first as f64 - u);
        for (j, slot) in out.iter_mut().enumerate().take(last).skip(first) {
            let next = env.cdf((j + 1) as f64 - u);
            *slot += energy * (next - prev);
            prev = next;
        }
    }
    out
}

/// The expectation from lambda (counts per bin before pile-up) and, with pile-up, the factors
/// its Jacobian needs: per bin e^(-x_i - S_i), x = lambda / C, S the sum of earlier x.
fn expectation(lambda: &[f64], cycles: Option<f64>) -> (Vec<f64>, Vec<f64>) {
    match cycles {
        None => (lambda.to_vec(), vec![1.0; lambda.len()]),
        Some(c) => {
            let mut survive = 1.0f64;
            let mut m = Vec::with_capacity(lambda.len());
            let mut direct = Vec::with_capacity(lambda.len());
            for &l in lambda {
                let x = (l / c).max(0.0);
                let keep = (-x).exp();
                m.push(c * survive * -(-x).exp_m1());
                direct.push(survive * keep);
                survive *= keep;
            }
            (m, direct)
        }
    }
}

/// The derivative of the expectation along a direction `v` of lambda: (J v)_i = direct_i v_i -
/// (m_i / C) sum_(k<i) v_k (pile-up), or v itself.
fn along(v: &[f64], m: &[f64], direct: &[f64], cycles: Option<f64>) -> Vec<f64> {
    match cycles {
        None => v.to_vec(),
        Some(c) => {
            let mut earlier = 0.0;
            v.iter()
                .zip(m.iter().zip(direct))
                .map(|(&vi, (&mi, &di))| {
                    let out = di * vi - mi / c * earlier;
                    earlier += vi;
                    out
                })
                .collect()
        }
    }
}

fn nll(measured: &[f64], model: &[f64]) -> f64 {
    measured
        .iter()
        .zip(model)
        .map(|(&h, &m)| {
            let m = m.max(MIN_EXPECTATION);
            m - h * m.ln()
        })
        .sum()
}

fn deviance(measured: &[f64], model: &[f64]) -> f64 {
    2.0 * measured
        .iter()
        .zip(model)
        .map(|(&h, &m)| {
            let m = m.max(MIN_EXPECTATION);
            let log_term = if h > 0.0 { h * (h / m).ln() } else { 0.0 };
            log_term - (h - m)
        })
        .sum::<f64>()
}

/// Gain and floor of one channel for a fixed template, by Fisher scoring from the weighted
/// least-squares start, with step halving that keeps every expectation positive and the
/// likelihood rising. Returns (gain, floor, model, 2x2 Fisher information).
fn fit_gain_floor(
    measured: &[f64],
    t: &[f64],
    cycles: Option<f64>,
) -> (f64, f64, Vec<f64>, [[f64; 2]; 2]) {
    let (g0, b0) = super::nuisance::weighted_gain_floor(measured, t);
    let (mut g, mut b) = (g0.max(0.0), b0.max(1e-6));
    let evaluate = |g: f64, b: f64| -> (Vec<f64>, Vec<f64>) {
        let lambda: Vec<f64> = t.iter().map(|v| g * v + b).collect();
        expectation(&lambda, cycles)
    };
    let (mut m, mut direct) = evaluate(g, b);
    let mut current = nll(measured, &m);
    let ones = vec![1.0; t.len()];
    let mut info = [[0.0; 2]; 2];
    for iteration in 0..60 {
        let jg = along(t, &m, &direct, cycles);
        let jb = along(&ones, &m, &direct, cycles);
        let (mut sg, mut sb) = (0.0, 0.0);
        info = [[0.0; 2]; 2];
        for i in 0..t.len() {
            let mi = m[i].max(MIN_EXPECTATION);
            let r = 1.0 - measured[i] / mi;
            sg += r * jg[i];
            sb += r * jb[i];
            info[0][0] += jg[i] * jg[i] / mi;
            info[0][1] += jg[i] * jb[i] / mi;
            info[1][1] += jb[i] * jb[i] / mi;
        }
        info[1][0] = info[0][1];
        if iteration == 59 {
            break;
        }
        let det = info[0][0] * info[1][1] - info[0][1] * info[0][1];
        if !(det > 0.0) {
            break;
        }
        let dg = -(info[1][1] * sg - info[0][1] * sb) / det;
        let db = -(info[0][0] * sb - info[0][1] * sg) / det;
        let mut step = 1.0;
        let mut moved = false;
        while step > 1e-8 {
            let (ng, nb) = (g + step * dg, b + step * db);
            if ng >= 0.0 && nb > 0.0 {
                let (nm, nd) = evaluate(ng, nb);
                let value = nll(measured, &nm);
                if value <= current {
                    let gained = current - value;
                    (g, b, m, direct, current) = (ng, nb, nm, nd, value);
                    moved = gained > 1e-12 * current.abs().max(1.0);
                    break;
                }
            }
            step *= 0.5;
        }
        if !moved {
            // One more pass recomputes the information at the final point.
            let jg = along(t, &m, &direct, cycles);
            let jb = along(&ones, &m, &direct, cycles);
            info = [[0.0; 2]; 2];
            for i in 0..t.len() {
                let mi = m[i].max(MIN_EXPECTATION);
                info[0][0] += jg[i] * jg[i] / mi;
                info[0][1] += jg[i] * jb[i] / mi;
                info[1][1] += jb[i] * jb[i] / mi;
            }
            info[1][0] = info[0][1];
            break;
        }
    }
    (g, b, m, info)
}

/// One channel's share of the global fit at the current globals: its profile log-likelihood
/// term, its gradient and Fisher information over the globals with gain and floor profiled out.
struct ChannelTerm {
    nll: f64,
    deviance: f64,
    /// The globals this channel depends on, and over them the gradient and the information.
    indices: Vec<usize>,
    gradient: Vec<f64>,
    information: Vec<Vec<f64>>,
}

/// Index of the globals: 0 the bin width (in units of the starting width, for conditioning),
/// 1 + c channel c's offset, then the response's parameters when fitted, then ln cycles.
struct Layout {
    channels: usize,
    /// The channel whose time scale stays 1, when the others' are fitted.
    scale_relative_to: Option<usize>,
    parametric: bool,
    pile_up: bool,
    width_unit_s: f64,
    geometry: usize,
}

impl Layout {
    fn scales(&self) -> usize {
        if self.scale_relative_to.is_some() {
            self.channels - 1
        } else {
            0
        }
    }

    fn len(&self) -> usize {
        self.geometry_index(0) + self.geometry
    }

    /// Index of geometry parameter k (after everything else).
    fn geometry_index(&self, k: usize) -> usize {
        self.cycles_index() + usize::from(self.pile_up) + k
    }

    /// Index of channel c's time scale, None for the channel held at 1 (or when not fitted).
    fn scale_index(&self, c: usize) -> Option<usize> {
        let reference = self.scale_relative_to?;
        (c != reference).then(|| 1 + self.channels + if c < reference { c } else { c - 1 })
    }

    fn shape_index(&self) -> usize {
        1 + self.channels + self.scales()
    }

    fn cycles_index(&self) -> usize {
        self.shape_index() + SHAPE_PARAMETERS * usize::from(self.parametric)
    }

    fn vector(&self, g: &Globals) -> Vec<f64> {
        let mut v = vec![g.bin_width_s / self.width_unit_s];
        v.extend(&g.offsets_bins);
        v.extend(
            (0..self.channels)
                .filter(|&c| self.scale_index(c).is_some())
                .map(|c| g.time_scales[c]),
        );
        if let Response::Parametric(shape) = g.response {
            v.extend(shape.to_vector());
        }
        if let Some(c) = g.cycles {
            v.push(c.ln());
        }
        v.extend(&g.geometry);
        v
    }

    fn globals(&self, v: &[f64]) -> Globals {
        let s = self.shape_index();
        Globals {
            bin_width_s: v[0] * self.width_unit_s,
            offsets_bins: v[1..1 + self.channels].to_vec(),
            time_scales: (0..self.channels)
                .map(|c| self.scale_index(c).map_or(1.0, |i| v[i]))
                .collect(),
            scale_relative_to: self.scale_relative_to,
            response: if self.parametric {
                Response::Parametric(PulseShape::from_vector(&v[s..s + SHAPE_PARAMETERS]))
            } else {
                Response::Reference
            },
            cycles: self.pile_up.then(|| v[self.cycles_index()].exp()),
            geometry: v[self.geometry_index(0)..self.len()].to_vec(),
        }
    }
}

/// Finite-difference step of each global in the layout's units (bin-width units, bins, logs).
fn step_of(layout: &Layout, index: usize) -> f64 {
    if index == 0 || (index > layout.channels && index < layout.shape_index()) {
        WIDTH_STEP
    } else if index <= layout.channels {
        OFFSET_STEP
    } else {
        LN_CYCLES_STEP
    }
}

/// The responses the model needs at `g`: the shared tabulated shape (None: each record's own)
/// and, for derivatives, the shape moved by + and - one step in each of its parameters.
struct Responses {
    shared: Option<SampledEnvelope>,
    moved: Vec<(SampledEnvelope, SampledEnvelope)>,
}

fn responses(
    g: &Globals,
    layout: &Layout,
    bins: usize,
    with_derivatives: bool,
) -> Option<Responses> {
    match g.response {
        Response::Reference => Some(Responses {
            shared: None,
            moved: Vec::new(),
        }),
        Response::Parametric(shape) => {
            let shared = shape.tabulated(bins)?;
            let mut moved = Vec::new();
            if with_derivatives {
                let base = shape.to_vector();
                for q in 0..SHAPE_PARAMETERS {
                    let h = step_of(layout, layout.shape_index() + q);
                    let at = |delta: f64| {
                        let mut v = base;
                        v[q] += delta;
                        PulseShape::from_vector(&v).tabulated(bins)
                    };
                    moved.push((at(h)?, at(-h)?));
                }
            }
            Some(Responses {
                shared: Some(shared),
                moved,
            })
        }
    }
}

fn channel_term(
    record: &SweepRecord,
    c: usize,
    g: &Globals,
    layout: &Layout,
    responses: &Responses,
    bins: usize,
    with_derivatives: bool,
) -> ChannelTerm {
    let measured = &record.channels[c].measured;
    let env = responses.shared.as_ref().unwrap_or(&record.light);
    let (w, o, sc, d) = (
        g.bin_width_s,
        g.offsets_bins[c],
        g.time_scales[c],
        g.geometry_shift_s(record, c),
    );
    let t = template(record, c, (w, o, sc, d), env, bins);
    let (gain, floor, m, _) = fit_gain_floor(measured, &t, g.cycles);
    let value = nll(measured, &m);
    let dev = deviance(measured, &m);
    if !with_derivatives {
        return ChannelTerm {
            nll: value,
            deviance: dev,
            indices: Vec::new(),
            gradient: Vec::new(),
            information: Vec::new(),
        };
    }
    let lambda: Vec<f64> = t.iter().map(|v| gain * v + floor).collect();
    let (_, direct) = expectation(&lambda, g.cycles);
    // d expectation / d parameter from a central difference of the template, through the
    // pile-up's Jacobian.
    let column = |plus: &[f64], minus: &[f64], h: f64| -> Vec<f64> {
        let d: Vec<f64> = plus
            .iter()
            .zip(minus)
            .map(|(p, q)| gain * (p - q) / (2.0 * h))
            .collect();
        along(&d, &m, &direct, g.cycles)
    };
    let dw = WIDTH_STEP * layout.width_unit_s;
    let mut columns = vec![
        along(&t, &m, &direct, g.cycles),
        along(&vec![1.0; bins], &m, &direct, g.cycles),
        column(
            &template(record, c, (w + dw, o, sc, d), env, bins),
            &template(record, c, (w - dw, o, sc, d), env, bins),
            WIDTH_STEP,
        ),
        column(
            &template(record, c, (w, o + OFFSET_STEP, sc, d), env, bins),
            &template(record, c, (w, o - OFFSET_STEP, sc, d), env, bins),
            OFFSET_STEP,
        ),
    ];
    let mut indices = vec![0, 1 + c];
    // A geometry parameter moves the channel's arrivals by J seconds per unit: through
    // u = s (t + shift) / w + o, its column is the offset's times s J / w.
    let offset_column = columns[3].clone();
    for k in 0..layout.geometry {
        let per_unit = record
            .geometry
            .get(c)
            .and_then(|j| j.get(k))
            .copied()
            .unwrap_or(0.0);
        let factor = sc * per_unit / w;
        columns.push(offset_column.iter().map(|v| v * factor).collect());
        indices.push(layout.geometry_index(k));
    }
    if let Some(index) = layout.scale_index(c) {
        columns.push(column(
            &template(record, c, (w, o, sc + WIDTH_STEP, d), env, bins),
            &template(record, c, (w, o, sc - WIDTH_STEP, d), env, bins),
            WIDTH_STEP,
        ));
        indices.push(index);
    }
    for (q, (plus, minus)) in responses.moved.iter().enumerate() {
        let index = layout.shape_index() + q;
        columns.push(column(
            &template(record, c, (w, o, sc, d), plus, bins),
            &template(record, c, (w, o, sc, d), minus, bins),
            step_of(layout, index),
        ));
        indices.push(index);
    }
    if let Some(cycles) = g.cycles {
        let at = |ln_c: f64| expectation(&lambda, Some(ln_c.exp())).0;
        let (plus, minus) = (
            at(cycles.ln() + LN_CYCLES_STEP),
            at(cycles.ln() - LN_CYCLES_STEP),
        );
        columns.push(
            plus.iter()
                .zip(&minus)
                .map(|(p, q)| (p - q) / (2.0 * LN_CYCLES_STEP))
                .collect(),
        );
        indices.push(layout.cycles_index());
    }
    let k = columns.len();
    let mut f = vec![vec![0.0; k]; k];
    let mut s = vec![0.0; k];
    for i in 0..bins {
        let mi = m[i].max(MIN_EXPECTATION);
        let r = 1.0 - measured[i] / mi;
        for a in 0..k {
            s[a] += r * columns[a][i];
            for b in a..k {
                f[a][b] += columns[a][i] * columns[b][i] / mi;
            }
        }
    }
    for a in 0..k {
        for b in 0..a {
            f[a][b] = f[b][a];
        }
    }
    // Profile out gain and floor (the first two): Schur complement.
    let (a00, a01, a11) = (f[0][0], f[0][1], f[1][1]);
    let det = a00 * a11 - a01 * a01;
    let inv = if det > 0.0 {
        [[a11 / det, -a01 / det], [-a01 / det, a00 / det]]
    } else {
        [[0.0; 2]; 2]
    };
    let n = k - 2;
    let mut information = vec![vec![0.0; n]; n];
    let mut gradient = vec![0.0; n];
    for a in 0..n {
        let fa = [f[2 + a][0], f[2 + a][1]];
        let proj = [
            inv[0][0] * fa[0] + inv[0][1] * fa[1],
            inv[1][0] * fa[0] + inv[1][1] * fa[1],
        ];
        gradient[a] = s[2 + a] - proj[0] * s[0] - proj[1] * s[1];
        for b in 0..n {
            information[a][b] = f[2 + a][2 + b] - proj[0] * f[0][2 + b] - proj[1] * f[1][2 + b];
        }
    }
    ChannelTerm {
        nll: value,
        deviance: dev,
        indices: indices[..].to_vec(),
        gradient,
        information,
    }
}

/// The summed terms of every channel of every record at `g`, in record order (the sum does not
/// depend on how rayon split the work); None when the response cannot be tabulated there.
fn totals(
    records: &[&SweepRecord],
    g: &Globals,
    layout: &Layout,
    bins: usize,
    with_derivatives: bool,
) -> Option<(f64, f64, Vec<f64>, Vec<Vec<f64>>)> {
    let responses = responses(g, layout, bins, with_derivatives)?;
    let terms: Vec<Vec<ChannelTerm>> = records
        .par_iter()
        .map(|r| {
            (0..layout.channels)
                .map(|c| channel_term(r, c, g, layout, &responses, bins, with_derivatives))
                .collect()
        })
        .collect();
    let p = layout.len();
    let (mut value, mut dev) = (0.0, 0.0);
    let mut gradient = vec![0.0; p];
    let mut information = vec![vec![0.0; p]; p];
    for term in terms.iter().flatten() {
        value += term.nll;
        dev += term.deviance;
        for (a, &ia) in term.indices.iter().enumerate() {
            gradient[ia] += term.gradient[a];
            for (b, &ib) in term.indices.iter().enumerate() {
                information[ia][ib] += term.information[a][b];
            }
        }
    }
    Some((value, dev, gradient, information))
}

/// Solve a symmetric positive-definite system by Cholesky; None if it is not.
fn solve_spd(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = a[i][i] - s;
                if !(d > 0.0) {
                    return None;
                }
                l[i][i] = d.sqrt();
            } else {
                l[i][j] = (a[i][j] - s) / l[j][j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let s: f64 = (0..i).map(|j| l[i][j] * y[j]).sum();
        y[i] = (b[i] - s) / l[i][i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| l[j][i] * x[j]).sum();
        x[i] = (y[i] - s) / l[i][i];
    }
    Some(x)
}

fn inverse_spd(a: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = a.len();
    let mut columns = Vec::with_capacity(n);
    for k in 0..n {
        let e: Vec<f64> = (0..n).map(|i| if i == k { 1.0 } else { 0.0 }).collect();
        columns.push(solve_spd(a, &e)?);
    }
    Some(
        (0..n)
            .map(|i| (0..n).map(|j| columns[j][i]).collect())
            .collect(),
    )
}

/// Fit the globals to `records` by maximum likelihood (see the module's documentation).
pub fn fit_sweep(
    records: &[&SweepRecord],
    settings: &SweepSettings,
) -> Result<SweepFit, SweepError> {
    let bins = check(records, settings)?;
    let layout = Layout {
        channels: settings.offsets_bins.len(),
        scale_relative_to: settings.scale_relative_to,
        parametric: matches!(settings.response, Response::Parametric(_)),
        pile_up: settings.cycles.is_some(),
        width_unit_s: settings.bin_width_s,
        geometry: settings.geometry_parameters,
    };
    let mut globals = Globals {
        bin_width_s: settings.bin_width_s,
        offsets_bins: settings.offsets_bins.clone(),
        time_scales: vec![1.0; settings.offsets_bins.len()],
        scale_relative_to: settings.scale_relative_to,
        cycles: settings.cycles,
        response: settings.response,
        geometry: vec![0.0; settings.geometry_parameters],
    };
    let scanned: Vec<&SweepRecord> = records
        .iter()
        .step_by(settings.scan_stride.max(1))
        .copied()
        .collect();
    globals.offsets_bins =
        scan_offsets(&scanned, &globals, &layout, settings.offset_scan_bins, bins).ok_or_else(
            || SweepError::Settings("the starting response cannot be tabulated".into()),
        )?;
    let mut warnings = Vec::new();
    let mut lambda = 1e-3;
    let (mut value, mut dev, mut gradient, mut information) =
        totals(records, &globals, &layout, bins, true).ok_or_else(|| {
            SweepError::Settings("the starting response cannot be tabulated".into())
        })?;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < settings.max_iterations {
        iterations += 1;
        let mut improved = false;
        // Levenberg-Marquardt: damp the diagonal until a step lowers the profile likelihood.
        for _ in 0..30 {
            let damped: Vec<Vec<f64>> = (0..layout.len())
                .map(|a| {
                    (0..layout.len())
                        .map(|b| information[a][b] * if a == b { 1.0 + lambda } else { 1.0 })
                        .collect()
                })
                .collect();
            let Some(step) = solve_spd(&damped, &gradient.iter().map(|g| -g).collect::<Vec<_>>())
            else {
                lambda *= 10.0;
                continue;
            };
            let mut v = layout.vector(&globals);
            for (x, d) in v.iter_mut().zip(&step) {
                *x += d;
            }
            let trial = layout.globals(&v);
            if !(trial.bin_width_s > 0.0) {
                lambda *= 10.0;
                continue;
            }
            let Some((trial_value, _, _, _)) = totals(records, &trial, &layout, bins, false) else {
                lambda *= 10.0;
                continue;
            };
            if trial_value < value {
                let gain = value - trial_value;
                globals = trial;
                lambda = (lambda / 10.0).max(1e-9);
                improved = true;
                // The expected decrease of a Newton step is half the quadratic form: below 1e-6
                // of a log-likelihood unit the parameters are settled far inside their errors.
                converged = gain < 1e-6;
                break;
            }
            lambda *= 10.0;
        }
        (value, dev, gradient, information) = totals(records, &globals, &layout, bins, true)
            .expect("the accepted globals were tabulated a moment ago");
        if !improved || converged {
            converged = true;
            break;
        }
    }
    let _ = value;
    if !converged {
        warnings.push(format!(
            "the global fit stopped after {iterations} iterations without settling"
        ));
    }
    // Covariance in natural units: the width's row and column scale by its unit.
    let covariance = match inverse_spd(&information) {
        Some(mut c) => {
            for a in 0..layout.len() {
                for b in 0..layout.len() {
                    let sa = if a == 0 { layout.width_unit_s } else { 1.0 };
                    let sb = if b == 0 { layout.width_unit_s } else { 1.0 };
                    c[a][b] *= sa * sb;
                }
            }
            c
        }
        None => {
            warnings.push(
                "the Fisher information of the global parameters is singular: the sweep cannot \
                 tell them apart"
                    .into(),
            );
            vec![vec![f64::NAN; layout.len()]; layout.len()]
        }
    };
    let channels_fitted = records.len() * layout.channels;
    let dof = (channels_fitted * bins).saturating_sub(2 * channels_fitted + layout.len());
    Ok(SweepFit {
        globals,
        covariance,
        deviance: dev,
        dof,
        iterations,
        records: records.len(),
        warnings,
    })
}

/// The run of bins around the peak of `signal` where it is at least `fraction` of its peak.
pub fn return_bins(signal: &[f64], fraction: f64) -> std::ops::Range<usize> {
    let (k, peak) =
        signal.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |b, (i, &v)| {
                if v > b.1 { (i, v) } else { b }
            },
        );
    let level = fraction * peak;
    let mut lo = k;
    while lo > 0 && signal[lo - 1] >= level {
        lo -= 1;
    }
    let mut hi = k + 1;
    while hi < signal.len() && signal[hi] >= level {
        hi += 1;
    }
    lo..hi
}

/// Score every channel of `record` under `globals`: gain and floor fitted, the rest fixed.
pub fn score_record(
    record: &SweepRecord,
    index: usize,
    globals: &Globals,
    return_fraction: f64,
) -> Vec<ChannelScore> {
    let bins = record.channels.first().map_or(0, |c| c.measured.len());
    (0..record.channels.len())
        .map(|c| {
            let measured = &record.channels[c].measured;
            let t = channel_template(record, c, globals, bins);
            let (gain, floor, model, info) = fit_gain_floor(measured, &t, globals.cycles);
            let det = info[0][0] * info[1][1] - info[0][1] * info[0][1];
            let se = if det > 0.0 {
                [(info[1][1] / det).sqrt(), (info[0][0] / det).sqrt()]
            } else {
                [f64::NAN; 2]
            };
            let signal: Vec<f64> = model.iter().map(|m| m - floor).collect();
            let window = return_bins(&signal, return_fraction);
            let r = pearson(&measured[window.clone()], &model[window.clone()]);
            let n = bins as f64;
            let rmse = (measured
                .iter()
                .zip(&model)
                .map(|(h, m)| (h - m) * (h - m))
                .sum::<f64>()
                / n)
                .sqrt();
            let (lo, hi) = measured
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            let peak_error_bins = sub_bin_peak(&model) - sub_bin_peak(measured);
            let above =
                |v: &[f64]| -> Vec<f64> { v.iter().map(|x| (x - floor).max(0.0)).collect() };
            let dof = bins.saturating_sub(2);
            let w = globals.bin_width_s;
            ChannelScore {
                record: index,
                channel: c,
                gain,
                floor,
                gain_floor_std_errors: se,
                return_bins: window,
                metrics: ChannelMetrics {
                    rmse,
                    nrmse: rmse / (hi - lo),
                    pearson_r: r,
                    goodness_per_dof: deviance(measured, &model) / dof.max(1) as f64,
                    dof,
                    peak_error_bins,
                    peak_error_ps: peak_error_bins * w * 1e12,
                    peak_error_path_mm: peak_error_bins * w * SPEED_OF_LIGHT_M_PER_S * 1e3,
                    emd_bins: earth_movers_distance(&above(measured), &above(&model))
                        .unwrap_or(f64::NAN),
                },
                model,
            }
        })
        .collect()
}

/// Score several records (in parallel, results in record order).
pub fn score_records(
    records: &[&SweepRecord],
    globals: &Globals,
    return_fraction: f64,
) -> Vec<Vec<ChannelScore>> {
    records
        .par_iter()
        .enumerate()
        .map(|(i, r)| score_record(r, i, globals, return_fraction))
        .collect()
}

/// The template of one channel under `globals` (before gain, floor and pile-up), on `bins`
/// sensor bins: what the sweep's model convolves, for callers that propagate other arrays on
/// the TPRF's grid (e.g. the render's variance) the same way.
pub fn channel_template(
    record: &SweepRecord,
    channel: usize,
    globals: &Globals,
    bins: usize,
) -> Vec<f64> {
    let shared = match globals.response {
        Response::Reference => None,
        Response::Parametric(shape) => shape.tabulated(bins),
    };
    template(
        record,
        channel,
        (
            globals.bin_width_s,
            globals.offsets_bins[channel],
            globals.time_scales[channel],
            globals.geometry_shift_s(record, channel),
        ),
        shared.as_ref().unwrap_or(&record.light),
        bins,
    )
}

/// The expected counts of one channel under `globals` at a given gain and floor (pile-up
/// included when the globals have it).
pub fn expected_counts(
    record: &SweepRecord,
    channel: usize,
    globals: &Globals,
    (gain, floor): (f64, f64),
    bins: usize,
) -> Vec<f64> {
    let t = channel_template(record, channel, globals, bins);
    let lambda: Vec<f64> = t.iter().map(|v| gain * v + floor).collect();
    expectation(&lambda, globals.cycles).0
}
