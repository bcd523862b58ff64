//! Fitting the TMF8820 forward model to the sweep and scoring it.
//!
//! Per record and zone only a gain and an ambient floor are fitted (weighted linear least squares,
//! Poisson weights 1 / max(counts, 1)). Once for the whole sweep: the bin width and one zero
//! offset per zone, chosen to minimise the summed squared sub-bin peak-position error over the
//! calibration records. Scores: the sub-bin peak position error (model minus measurement, bins),
//! Pearson r over the bins from 3 before to 6 after the measured peak, and the same r after the
//! best extra shift of the model within half a bin (timing removed).

use super::dataset::{BINS, Record, Sweep, ZONES};
use super::plane::ZoneDirections;
use crate::sensor::convolve::convolve;
use crate::sensor::light::{LightEnvelope, SampledEnvelope};
use crate::sensor::spad::coates;
use crate::tprf::TimeAxis;

/// Fine TPRF bins per sensor bin in the forward model.
pub const FINE_PER_BIN: usize = 16;
/// The Pearson window: bins before and after the measured peak bin.
pub const WINDOW_BEFORE: usize = 3;
pub const WINDOW_AFTER: usize = 6;

/// The sensor's timing calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub bin_width_s: f64,
    /// Where a zero-length path puts the start of the reference envelope, bins, per zone.
    pub zero_offset_bins: [f64; ZONES],
}

/// One record's and zone's comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    pub distance_m: f64,
    pub zone: usize,
    pub measured_peak_bins: f64,
    pub model_peak_bins: f64,
    pub peak_error_bins: f64,
    pub pearson_r: f64,
    pub pearson_r_shifted: f64,
    pub gain: f64,
    pub ambient: f64,
}

/// The reference channel as an envelope: floor (median of bins 0-9) removed, bins 0-9 zeroed,
/// negative values clipped, on sensor bins from t = 0.
pub fn reference_envelope(reference: &[f64], bin_width_s: f64) -> Option<LightEnvelope> {
    let mut head: Vec<f64> = reference.iter().take(10).copied().collect();
    head.sort_by(|a, b| a.total_cmp(b));
    let floor = head.get(head.len() / 2).copied().unwrap_or(0.0);
    let values: Vec<f64> = reference
        .iter()
        .enumerate()
        .map(|(i, v)| if i < 10 { 0.0 } else { (v - floor).max(0.0) })
        .collect();
    SampledEnvelope::new(0.0, bin_width_s, &values)
        .ok()
        .map(LightEnvelope::Sampled)
}

/// The forward model's per-zone direction tables, built once per sweep.
pub struct Model<'a> {
    pub sweep: &'a Sweep,
    zones: Vec<ZoneDirections>,
}

impl<'a> Model<'a> {
    pub fn new(sweep: &'a Sweep) -> Self {
        Model {
            sweep,
            zones: sweep.zones.iter().map(ZoneDirections::new).collect(),
        }
    }

    /// The zone's TPRF at the record's distance, on fine bins of the sensor's bin width / 16.
    pub fn tprf(&self, record: &Record, zone: usize, bin_width_s: f64) -> (Vec<f64>, TimeAxis) {
        self.zones[zone].tprf(record.distance_m, bin_width_s / FINE_PER_BIN as f64)
    }
}

/// The model histogram (before gain and ambient) from a zone TPRF.
pub fn model_histogram(
    tprf: &(Vec<f64>, TimeAxis),
    bin_width_s: f64,
    zero_offset_bins: f64,
    envelope: &LightEnvelope,
) -> Vec<f64> {
    let out = TimeAxis::from_seconds(-zero_offset_bins * bin_width_s, bin_width_s, BINS);
    convolve(&tprf.0, &tprf.1, envelope, &out)
}

/// Gain and ambient minimising sum (h - g m - a)^2 / max(h, 1).
pub fn fit_gain_ambient(model: &[f64], measured: &[f64]) -> (f64, f64) {
    crate::compare::nuisance::weighted_gain_floor(measured, model)
}

// The peak and correlation scores are the comparison's own, shared with `tprf compare`.
pub use crate::compare::metrics::{pearson, sub_bin_peak};

fn window(h: &[f64]) -> std::ops::Range<usize> {
    let k = sub_bin_peak(h).round() as usize;
    k.saturating_sub(WINDOW_BEFORE)..(k + WINDOW_AFTER + 1).min(h.len())
}

/// How measured histograms are prepared before comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Preparation {
    /// As recorded.
    Raw,
    /// Coates-corrected for first-photon pile-up over this many cycles (an assumed figure).
    Coates { cycles: f64 },
}

fn prepared(h: &[f64], prep: Preparation) -> Vec<f64> {
    match prep {
        Preparation::Raw => h.to_vec(),
        Preparation::Coates { cycles } => coates(h, cycles)
            .into_iter()
            .map(|v| if v.is_finite() { v } else { cycles })
            .collect(),
    }
}

/// Score one record and zone under a calibration.
pub fn score(
    model: &Model,
    record: &Record,
    zone: usize,
    cal: &Calibration,
    prep: Preparation,
) -> Option<Score> {
    let envelope = reference_envelope(&record.reference, cal.bin_width_s)?;
    let measured = prepared(&record.hists[zone], prep);
    let offset = cal.zero_offset_bins[zone];
    let tprf = model.tprf(record, zone, cal.bin_width_s);
    let fitted = |shift: f64| {
        let m = model_histogram(&tprf, cal.bin_width_s, offset + shift, &envelope);
        let (g, a) = fit_gain_ambient(&m, &measured);
        (m.iter().map(|v| g * v + a).collect::<Vec<f64>>(), g, a)
    };
    let (fit, gain, ambient) = fitted(0.0);
    let win = window(&measured);
    let r_of = |m: &[f64]| pearson(&measured[win.clone()], &m[win.clone()]);
    let r = r_of(&fit);
    // Timing removed: the best r over extra shifts in [-0.5, 0.5] bins, a coarse scan in steps of
    // 0.1 then a golden-section refinement around the best step (r is smooth in the shift).
    let r_at = |s: f64| r_of(&fitted(s).0);
    let best_step = (-5..=5).map(|k| k as f64 * 0.1).map(|s| (s, r_at(s))).fold(
        (0.0, f64::NEG_INFINITY),
        |b, x| if x.1 > b.1 { x } else { b },
    );
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = ((best_step.0 - 0.1).max(-0.5), (best_step.0 + 0.1).min(0.5));
    let (mut c, mut d) = (b - ratio * (b - a), a + ratio * (b - a));
    let (mut fc, mut fd) = (r_at(c), r_at(d));
    while b - a > 1e-3 {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - ratio * (b - a);
            fc = r_at(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + ratio * (b - a);
            fd = r_at(d);
        }
    }
    let r_best = r.max(best_step.1).max(fc).max(fd);
    let measured_peak = sub_bin_peak(&measured);
    let model_peak = sub_bin_peak(&fit);
    Some(Score {
        distance_m: record.distance_m,
        zone,
        measured_peak_bins: measured_peak,
        model_peak_bins: model_peak,
        peak_error_bins: model_peak - measured_peak,
        pearson_r: r,
        pearson_r_shifted: r_best,
        gain,
        ambient,
    })
}

/// Peak error of one record and zone (model minus measurement, bins) without the shape scores.
fn peak_error(
    tprf: &(Vec<f64>, TimeAxis),
    envelope: &LightEnvelope,
    measured: &[f64],
    width: f64,
    offset: f64,
) -> f64 {
    let m = model_histogram(tprf, width, offset, envelope);
    let (g, a) = fit_gain_ambient(&m, measured);
    let model: Vec<f64> = m.iter().map(|v| g * v + a).collect();
    sub_bin_peak(&model) - sub_bin_peak(measured)
}

/// For a bin width, each zone's offset by fixed-point iteration (the model's peak moves one bin
/// per bin of offset), and the summed squared peak error over the records.
fn offsets_for_width(model: &Model, records: &[&Record], width: f64) -> ([f64; ZONES], f64) {
    let mut offsets = [-1.5; ZONES];
    let mut total = 0.0;
    let envelopes: Vec<Option<LightEnvelope>> = records
        .iter()
        .map(|r| reference_envelope(&r.reference, width))
        .collect();
    for (zone, offset) in offsets.iter_mut().enumerate() {
        let tprfs: Vec<_> = records.iter().map(|r| model.tprf(r, zone, width)).collect();
        let mut sum_sq = 0.0;
        for _ in 0..4 {
            let errors: Vec<f64> = records
                .iter()
                .zip(&tprfs)
                .zip(&envelopes)
                .filter_map(|((r, t), e)| {
                    e.as_ref()
                        .map(|e| peak_error(t, e, &r.hists[zone], width, *offset))
                })
                .collect();
            let n = errors.len().max(1) as f64;
            let mean = errors.iter().sum::<f64>() / n;
            sum_sq = errors.iter().map(|e| e * e).sum::<f64>();
            *offset -= mean;
            if mean.abs() < 1e-4 {
                break;
            }
        }
        total += sum_sq;
    }
    (offsets, total)
}

/// Fit the bin width (golden-section search in [lo, hi] seconds) and per-zone offsets on the
/// records with distances in `[min_m, max_m]`.
pub fn calibrate(model: &Model, min_m: f64, max_m: f64, width_range_s: (f64, f64)) -> Calibration {
    let records: Vec<&Record> = records_within(model.sweep, min_m, max_m);
    calibrate_on(model, &records, width_range_s)
}

/// The records with distances in `[min_m, max_m]` (1 nm slack for the file's rounding), in file
/// order.
pub fn records_within(sweep: &Sweep, min_m: f64, max_m: f64) -> Vec<&Record> {
    sweep
        .records
        .iter()
        .filter(|r| r.distance_m >= min_m - 1e-9 && r.distance_m <= max_m + 1e-9)
        .collect()
}

/// Fit the bin width and per-zone offsets on exactly these records (a held-out check fits on
/// one part of a sweep and scores the rest).
pub fn calibrate_on(model: &Model, records: &[&Record], (lo, hi): (f64, f64)) -> Calibration {
    let cost = |w: f64| offsets_for_width(model, records, w).1;
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let mut c = b - ratio * (b - a);
    let mut d = a + ratio * (b - a);
    let (mut fc, mut fd) = (cost(c), cost(d));
    // 0.05 ps is far below what the peak errors can resolve.
    while b - a > 0.05e-12 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - ratio * (b - a);
            fc = cost(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + ratio * (b - a);
            fd = cost(d);
        }
    }
    let width = 0.5 * (a + b);
    let (offsets, _) = offsets_for_width(model, records, width);
    Calibration {
        bin_width_s: width,
        zero_offset_bins: offsets,
    }
}

/// The laser cycles per frame that make the Coates-corrected near records agree best: the value
/// on a log grid from `lo` to `hi` (`steps` points) minimising the summed squared peak error over
/// all zones of the records closer than `below_m`. This is one extra global parameter, fitted only
/// to say how far the first-photon pile-up model reaches; the main check does not use it.
pub fn fit_cycles(
    model: &Model,
    cal: &Calibration,
    below_m: f64,
    (lo, hi): (f64, f64),
    steps: usize,
) -> (f64, f64) {
    let near: Vec<&Record> = model
        .sweep
        .records
        .iter()
        .filter(|r| r.distance_m < below_m - 1e-9)
        .collect();
    let mut best = (lo, f64::INFINITY);
    for k in 0..steps.max(2) {
        let cycles = lo * (hi / lo).powf(k as f64 / (steps.max(2) - 1) as f64);
        let mut cost = 0.0;
        for r in &near {
            let Some(envelope) = reference_envelope(&r.reference, cal.bin_width_s) else {
                continue;
            };
            for zone in 0..ZONES {
                let measured = prepared(&r.hists[zone], Preparation::Coates { cycles });
                let tprf = model.tprf(r, zone, cal.bin_width_s);
                let e = peak_error(
                    &tprf,
                    &envelope,
                    &measured,
                    cal.bin_width_s,
                    cal.zero_offset_bins[zone],
                );
                cost += e * e;
            }
        }
        if cost < best.1 {
            best = (cycles, cost);
        }
    }
    best
}

/// Median and 90th percentile (nearest rank) of `values`.
pub fn median_p90(values: &mut [f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    values.sort_by(|a, b| a.total_cmp(b));
    let n = values.len();
    let median = if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    };
    let rank = ((0.9 * n as f64).ceil() as usize).clamp(1, n) - 1;
    (median, values[rank])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_and_ambient_are_recovered() {
        let m: Vec<f64> = (0..50)
            .map(|i| (-(i as f64 - 20.0).powi(2) / 8.0).exp())
            .collect();
        let h: Vec<f64> = m.iter().map(|v| 1000.0 * v + 30.0).collect();
        let (g, a) = fit_gain_ambient(&m, &h);
        assert!((g - 1000.0).abs() < 1e-6 && (a - 30.0).abs() < 1e-6);
    }

    #[test]
    fn median_and_p90_by_nearest_rank() {
        let mut v: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(median_p90(&mut v), (5.5, 9.0));
    }
}
