//! The sensor unit fitted once across a sweep of histogram records and judged: the fit's start
//! taken from a sensor model, records split for held-out scoring (fit on one part, score on the
//! other), and the headline figures of the scores (median and 90th percentile of the absolute
//! peak error, median Pearson r over the return), for one channel or all.

use super::sweep::{
    ChannelScore, PulseShape, Response, SweepError, SweepFit, SweepRecord, SweepSettings,
    fit_sweep, score_records,
};
use crate::sensor::light::{LightEnvelope, SampledEnvelope};
use crate::sensor::{Readout, Sensor};

/// A fit and the scores of the records it was judged on.
#[derive(Debug, Clone)]
pub struct Judged {
    pub fit: SweepFit,
    /// (record's distance, its channels' scores) for every scored record.
    pub scores: Vec<(f64, Vec<ChannelScore>)>,
}

/// Fit on `fit_on`, score `scored` (the same records for in-sample figures).
pub fn fit_and_score(
    fit_on: &[&SweepRecord],
    scored: &[&SweepRecord],
    settings: &SweepSettings,
) -> Result<Judged, SweepError> {
    let fit = fit_sweep(fit_on, settings)?;
    let scores = score_records(scored, &fit.globals, settings.return_fraction)
        .into_iter()
        .zip(scored)
        .map(|(s, r)| (r.value, s))
        .collect();
    Ok(Judged { fit, scores })
}

/// Median and 90th percentile (nearest rank).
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

/// The headline figures of a set of scores, for one zone or all.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figures {
    pub abs_peak_error_median: f64,
    pub abs_peak_error_p90: f64,
    pub pearson_r_median: f64,
    pub count: usize,
}

pub fn figures(scores: &[(f64, Vec<ChannelScore>)], zone: Option<usize>) -> Figures {
    let picked: Vec<&ChannelScore> = scores
        .iter()
        .flat_map(|(_, s)| s.iter())
        .filter(|s| zone.is_none_or(|z| s.channel == z))
        .collect();
    let (pe, p90) = median_p90(
        &mut picked
            .iter()
            .map(|s| s.metrics.peak_error_bins.abs())
            .collect::<Vec<_>>(),
    );
    let (r, _) = median_p90(
        &mut picked
            .iter()
            .map(|s| s.metrics.pearson_r)
            .collect::<Vec<_>>(),
    );
    Figures {
        abs_peak_error_median: pe,
        abs_peak_error_p90: p90,
        pearson_r_median: r,
        count: picked.len(),
    }
}

/// Which records a held-out check fits on and which it scores (records sorted by the swept
/// parameter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeldOut {
    /// No held-out check.
    None,
    /// Ranks 0, 2, 4, ... fitted, ranks 1, 3, 5, ... scored: interpolation.
    Alternate,
    /// The lower half of the parameter's range fitted, the upper half scored: extrapolation.
    Far,
}

impl HeldOut {
    pub fn name(self) -> &'static str {
        match self {
            HeldOut::None => "none",
            HeldOut::Alternate => "alternate",
            HeldOut::Far => "far",
        }
    }

    /// How the split is described in a report.
    pub fn description(self, split_value: f64) -> String {
        match self {
            HeldOut::None => "no held-out check".into(),
            HeldOut::Alternate => "records sorted by the swept parameter: ranks 0, 2, 4, ... fitted, ranks 1, 3, 5, ... scored".into(),
            HeldOut::Far => format!(
                "records with the swept parameter at most {split_value} fitted, the others scored"
            ),
        }
    }
}

/// The records a held-out check fits on and scores, from records sorted by value; and the
/// split value of [`HeldOut::Far`] (the middle of the values' range).
pub fn held_out_split<'a>(
    sorted: &[&'a SweepRecord],
    how: HeldOut,
) -> Option<(Vec<&'a SweepRecord>, Vec<&'a SweepRecord>, f64)> {
    match how {
        HeldOut::None => None,
        HeldOut::Alternate => Some((
            sorted.iter().step_by(2).copied().collect(),
            sorted.iter().skip(1).step_by(2).copied().collect(),
            f64::NAN,
        )),
        HeldOut::Far => {
            let (lo, hi) = (sorted.first()?.value, sorted.last()?.value);
            let split = 0.5 * (lo + hi);
            let (fit, scored) = sorted.iter().partition(|r| r.value <= split + 1e-9);
            Some((fit, scored, split))
        }
    }
}

/// A sweep fitted in sample and, when asked, held out.
#[derive(Debug, Clone)]
pub struct UnitOutcome {
    pub in_sample: Judged,
    /// The split, its description and what it gave.
    pub held_out: Option<(HeldOut, String, Judged)>,
}

/// Fit the unit on every record and score them; then the held-out check. Records are sorted
/// by their value first.
pub fn fit_unit(
    records: &[&SweepRecord],
    settings: &SweepSettings,
    held_out: HeldOut,
) -> Result<UnitOutcome, SweepError> {
    let mut sorted = records.to_vec();
    sorted.sort_by(|a, b| a.value.total_cmp(&b.value));
    let in_sample = fit_and_score(&sorted, &sorted, settings)?;
    let held_out = match held_out_split(&sorted, held_out) {
        Some((fit_on, scored, split)) if !fit_on.is_empty() && !scored.is_empty() => Some((
            held_out,
            held_out.description(split),
            fit_and_score(&fit_on, &scored, settings)?,
        )),
        _ => None,
    };
    Ok(UnitOutcome {
        in_sample,
        held_out,
    })
}

/// The starting pulse of a fitted response: a few tenths of a bin wide with a tail, refined by
/// the fit.
pub const START_PULSE: PulseShape = PulseShape {
    sigma_bins: 0.5,
    tau_fast_bins: 1.0,
    tau_slow_bins: 4.0,
    slow_fraction: 0.2,
};

/// What the unit's response is, in a sweep fitted from a sensor model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitResponse {
    /// One pulse shape fitted for the sweep.
    Fitted,
    /// Each record's own light envelope (its reference channel, or the sensor's envelope).
    Reference,
}

/// Why a sensor cannot start a unit fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitStartError {
    #[error("the sensor is not a histogram sensor: a unit fit needs counts in bins")]
    NotHistogram,
    #[error("the sensor's light envelope has no peak to place the fitted pulse at")]
    NoPeak,
}

/// The fit's start from a histogram sensor model: its bin width and per-channel zero offsets
/// (moved, for a fitted pulse that peaks near its origin, by where the sensor's own light
/// envelope peaks, since the offsets were written for that envelope), its pile-up over its
/// cycles when it models pile-up, and per-channel time scales relative to `centre` when given.
pub fn unit_start(
    sensor: &Sensor,
    channels: usize,
    centre: Option<usize>,
    response: UnitResponse,
) -> Result<SweepSettings, UnitStartError> {
    let Readout::Histogram {
        start_s,
        bin_width_s,
        zero_offset_bins,
        pile_up,
        ..
    } = &sensor.readout
    else {
        return Err(UnitStartError::NotHistogram);
    };
    let shift = match response {
        UnitResponse::Reference => 0.0,
        UnitResponse::Fitted => {
            envelope_peak_bins(sensor, *bin_width_s).ok_or(UnitStartError::NoPeak)?
        }
    };
    // The sensor puts a zero-length path `offset - start / width` bins into its histogram.
    let origin_bins = start_s / bin_width_s;
    let offsets_bins = (0..channels)
        .map(|c| zero_offset_bins.get(c).copied().unwrap_or(0.0) - origin_bins + shift)
        .collect();
    Ok(SweepSettings {
        bin_width_s: *bin_width_s,
        offsets_bins,
        cycles: pile_up.then_some(sensor.cycles),
        scale_relative_to: centre.filter(|_| channels > 1),
        response: match response {
            UnitResponse::Reference => Response::Reference,
            UnitResponse::Fitted => Response::Parametric(START_PULSE),
        },
        return_fraction: 0.01,
        max_iterations: 50,
        offset_scan_bins: (-3.0, 3.0),
        scan_stride: 8,
        geometry_parameters: 0,
    })
}

/// Where the sensor's light envelope is densest, in bins of `bin_width_s` (the mean of the
/// densest 1/8-bin step over the envelope's support).
fn envelope_peak_bins(sensor: &Sensor, bin_width_s: f64) -> Option<f64> {
    let (lo, hi) = sensor.light.support_s();
    let step = bin_width_s / 8.0;
    if !(lo.is_finite() && hi.is_finite() && hi >= lo && step > 0.0) {
        return None;
    }
    let steps = (((hi - lo) / step).ceil() as usize).clamp(1, 1 << 20);
    let (mut best, mut at) = (f64::NEG_INFINITY, None);
    for k in 0..steps {
        let a = lo + k as f64 * step;
        let mass = sensor.light.cdf(a + step) - sensor.light.cdf(a);
        if mass > best {
            best = mass;
            at = Some((a + 0.5 * step) / bin_width_s);
        }
    }
    at.filter(|_| best > 0.0)
}

/// A light envelope on the bin scale a sweep record's response is read on (times in bins of
/// `bin_width_s`), sampled in eighths of a bin over its support: what a record without a
/// reference channel of its own takes as its [`Response::Reference`] envelope. None when the
/// width is not positive or the envelope has no finite support.
pub fn envelope_in_bins(light: &LightEnvelope, bin_width_s: f64) -> Option<SampledEnvelope> {
    let (lo, hi) = light.support_s();
    if !(lo.is_finite() && hi.is_finite() && hi >= lo && bin_width_s > 0.0) {
        return None;
    }
    let step = bin_width_s / 8.0;
    // Half a step either side, so an impulse (zero-width support) keeps its energy.
    let lo = lo - 0.5 * step;
    let steps = (((hi - lo) / step).ceil() as usize + 1).clamp(1, 1 << 20);
    let mass: Vec<f64> = (0..steps)
        .map(|k| {
            let a = lo + k as f64 * step;
            light.cdf(a + step) - light.cdf(a)
        })
        .collect();
    SampledEnvelope::new(lo / bin_width_s, 0.125, &mass).ok()
}
