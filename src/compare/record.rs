//! One histogram record against its simulation: the sensor's noise-free expectation of a
//! rendered TPRF on bins `per_bin` times finer than the sensor's own (so the offset can be fitted
//! to a fraction of a bin), fitted to each channel of the record, and scored.

use super::metrics::{Agreement, agreement};
use super::nuisance::{FitError, FitSettings, NoiseModel, NuisanceFit, fit_nuisance};
use crate::sensor::{Readout, Sensor, SensorError};
use crate::tprf::TimeAxis;

/// One channel's fit and scores.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelComparison {
    pub channel: usize,
    pub fit: NuisanceFit,
    pub agreement: Agreement,
}

#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("the sensor reads {0}, not histograms: this comparison needs a histogram sensor")]
    NotHistogram(&'static str),
    #[error("the record has {measured} channels but the simulation {simulated}")]
    ChannelCount { measured: usize, simulated: usize },
    #[error("channel {channel}: {source}")]
    Fit { channel: usize, source: FitError },
    #[error(transparent)]
    Sensor(#[from] SensorError),
    #[error("the scene: {0}")]
    Scene(Box<crate::scene::SceneError>),
    #[error("rendering the scene: {0}")]
    Render(#[from] crate::render::RenderError),
    #[error("{0}")]
    Record(String),
}

impl From<crate::scene::SceneError> for CompareError {
    fn from(e: crate::scene::SceneError) -> Self {
        CompareError::Scene(Box::new(e))
    }
}

/// The histogram sensor with every bin cut into `per_bin` (its zero offsets counted in the
/// finer bins). Pile-up and afterpulsing are left out: both depend on the counts per bin, which
/// the gain being fitted does not know, so the fine expectation is the linear part of the model.
pub fn fine_histogram_sensor(sensor: &Sensor, per_bin: usize) -> Result<Sensor, CompareError> {
    let per_bin = per_bin.max(1);
    let mut fine = sensor.clone();
    match &mut fine.readout {
        Readout::Histogram {
            bin_width_s,
            bins,
            zero_offset_bins,
            pile_up,
            afterpulse_probability,
            ..
        } => {
            *bin_width_s /= per_bin as f64;
            *bins *= per_bin;
            zero_offset_bins
                .iter_mut()
                .for_each(|z| *z *= per_bin as f64);
            *pile_up = false;
            *afterpulse_probability = 0.0;
        }
        Readout::Envelopes { .. } => return Err(CompareError::NotHistogram("gated envelopes")),
        Readout::Cw(_) => return Err(CompareError::NotHistogram("CW phase samples")),
        _ => return Err(CompareError::NotHistogram("scope voltages")),
    }
    Ok(fine)
}

/// Fit and score every channel of a measured histogram record against the TPRF of each pixel
/// (`pixels[c]` for channel c, on `grid`), sensed by `sensor`'s histogram model at `per_bin`
/// fine bins per sensor bin; Poisson noise.
pub fn compare_histograms(
    measured: &[Vec<f64>],
    pixels: &[&[f64]],
    grid: &TimeAxis,
    sensor: &Sensor,
    per_bin: usize,
    settings: &FitSettings,
) -> Result<Vec<ChannelComparison>, CompareError> {
    if measured.len() != pixels.len() {
        return Err(CompareError::ChannelCount {
            measured: measured.len(),
            simulated: pixels.len(),
        });
    }
    let fine = fine_histogram_sensor(sensor, per_bin)?;
    let bin_width_s = match &sensor.readout {
        Readout::Histogram { bin_width_s, .. } => *bin_width_s,
        _ => unreachable!("fine_histogram_sensor accepted only histograms"),
    };
    let simulated = fine.sense_bins(pixels, grid, "zone")?.expected;
    measured
        .iter()
        .zip(&simulated)
        .enumerate()
        .map(|(channel, (record, sim))| {
            let fit = fit_nuisance(record, sim, per_bin, NoiseModel::Poisson, settings)
                .map_err(|source| CompareError::Fit { channel, source })?;
            let agreement = agreement(record, &fit, bin_width_s);
            Ok(ChannelComparison {
                channel,
                fit,
                agreement,
            })
        })
        .collect()
}
