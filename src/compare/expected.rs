//! What a record should hold according to the simulation: a rendered TPRF through the sensor's
//! noise-free, linear model onto the record's own bins cut `per_bin` times finer (so the fit can
//! shift it by a fraction of a bin), bounce layer by bounce layer. Also which stretch of optical
//! path a render must cover for a record, so a comparison renders only what the record can see.

use crate::sensor::{Readout, Sensor, SensorError};
use crate::tprf::{TimeAxis, Tprf};
use crate::units::SPEED_OF_LIGHT_M_PER_S;

/// A record's time bins: bin i covers [start + i width, start + (i + 1) width) after the
/// trigger (a scope sample is the mean over its bin, centred on its time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordBins {
    pub start_s: f64,
    pub width_s: f64,
    pub bins: usize,
}

/// The simulation of one record, on fine bins.
#[derive(Debug, Clone, PartialEq)]
pub struct Expected {
    pub per_bin: usize,
    pub layer_names: Vec<String>,
    /// `[channel][layer][fine bin]`, in the record's unit (counts, volts); no background.
    pub layers: Vec<Vec<Vec<f64>>>,
    /// `[channel][fine bin]`: the sum of the layers.
    pub total: Vec<Vec<f64>>,
    /// The render's relative standard error of each channel's simulated signal (0 for the
    /// deterministic cells solver).
    pub relative_std_error: Vec<f64>,
}

/// The record's sensor with its background switched off: the floor is fitted, and a linear
/// model sensed layer by layer must not add it once per layer.
fn without_background(sensor: &Sensor) -> Sensor {
    let mut s = sensor.clone();
    s.ambient_electrons_per_s = 0.0;
    s.dark_counts_per_s = 0.0;
    s
}

/// The optical path (metres, start and end) a render must cover so that the record's bins,
/// shifted by any offset in `shift_range_bins` (positive: the record later than the scene
/// alone), see every bit of light that can reach them through the sensor's pulse, jitter and
/// (for a scope) low-pass. The start is never below 0.
pub fn path_window_m(
    sensor: &Sensor,
    record: &RecordBins,
    shift_range_bins: (f64, f64),
) -> (f64, f64) {
    let (mut lo, mut hi) = sensor.light.support_s();
    if let Some(j) = &sensor.jitter {
        let (a, b) = j.support_s();
        lo += a;
        hi += b;
    }
    // Where a zero-length path lands, relative to the record's bins.
    let (mut zero_lo, mut zero_hi) = (0.0, 0.0);
    let mut tail = 0.0;
    match &sensor.readout {
        Readout::Histogram {
            zero_offset_bins,
            bin_width_s,
            ..
        } => {
            for z in zero_offset_bins {
                zero_lo = f64::min(zero_lo, z * bin_width_s);
                zero_hi = f64::max(zero_hi, z * bin_width_s);
            }
        }
        Readout::Scope { lowpass, .. } => {
            // The filter remembers light from before a sample: a few time constants per section.
            tail = 10.0 * lowpass.section_tau_s() * lowpass.order.max(1) as f64;
        }
        _ => {}
    }
    let begin = record.start_s - zero_hi - hi - tail - shift_range_bins.1 * record.width_s;
    let end = record.start_s + record.bins as f64 * record.width_s
        - zero_lo
        - lo
        - shift_range_bins.0 * record.width_s;
    (
        (begin * SPEED_OF_LIGHT_M_PER_S).max(0.0),
        (end * SPEED_OF_LIGHT_M_PER_S).max(0.0),
    )
}

/// Per-pixel layer bins of `tprf`, for pixels `pixels` (all when a photodiode sums them).
fn layer_pixels(tprf: &Tprf, layer: usize) -> Vec<&[f64]> {
    (0..tprf.pixels.count())
        .map(|p| tprf.pixel_layer(layer, p))
        .collect()
}

fn layer_names(tprf: &Tprf) -> Vec<String> {
    let beyond = tprf.beyond_layer();
    (0..tprf.layer_count())
        .map(|k| {
            if k == beyond {
                format!("beyond_{}", tprf.max_bounce)
            } else {
                format!("bounce_{k}")
            }
        })
        .collect()
}

/// Sum layers into totals.
fn totals(layers: &[Vec<Vec<f64>>]) -> Vec<Vec<f64>> {
    layers
        .iter()
        .map(|channel| {
            let mut sum = vec![0.0; channel.first().map_or(0, Vec::len)];
            for layer in channel {
                sum.iter_mut().zip(layer).for_each(|(s, v)| *s += v);
            }
            sum
        })
        .collect()
}

/// Relative standard error of a sum with variance `variance`.
fn relative(sum: f64, variance: f64) -> f64 {
    if sum > 0.0 {
        variance.max(0.0).sqrt() / sum
    } else {
        0.0
    }
}

/// The histogram sensor's expectation of each zone (one per pixel of `tprf`) on `per_bin` fine
/// bins per sensor bin, layer by layer. `fine` must be the sensor cut by
/// [`super::record::fine_histogram_sensor`].
pub fn expected_histograms(
    tprf: &Tprf,
    fine: &Sensor,
    per_bin: usize,
) -> Result<Expected, SensorError> {
    let sensor = without_background(fine);
    let grid = tprf.axis.in_seconds();
    let names = layer_names(tprf);
    let pixels = tprf.pixels.count();
    let mut layers = vec![Vec::with_capacity(names.len()); pixels];
    for k in 0..names.len() {
        let sensed = sensor.sense_bins(&layer_pixels(tprf, k), &grid, tprf.pixels.kind)?;
        for (p, values) in sensed.expected.into_iter().enumerate() {
            layers[p].push(values);
        }
    }
    let relative_std_error = (0..pixels)
        .map(|p| {
            let sum: f64 = tprf.pixel_total(p).iter().sum();
            relative(sum, tprf.pixel_sum_variance[p])
        })
        .collect();
    Ok(Expected {
        per_bin,
        layer_names: names,
        total: totals(&layers),
        layers,
        relative_std_error,
    })
}

/// A photodiode into a scope: the pixels' mean light (a photodiode sums what reaches its area)
/// through the sensor's analog front end, each record bin the mean voltage over it (as a
/// sampling scope's track-and-hold averages), on `per_bin` fine bins per record bin whose sum
/// is the record bin's value. One channel.
pub fn expected_scope(
    tprf: &Tprf,
    sensor: &Sensor,
    record: &RecordBins,
    per_bin: usize,
) -> Result<Expected, SensorError> {
    if !matches!(sensor.readout, Readout::Scope { .. }) {
        return Err(SensorError::invalid(
            "readout",
            "a scope record is simulated through a sensor with a scope readout".into(),
        ));
    }
    let sensor = without_background(sensor);
    let grid: TimeAxis = tprf.axis.in_seconds();
    let names = layer_names(tprf);
    let pixels = tprf.pixels.count().max(1);
    let per_bin = per_bin.max(1);
    let fine_width = record.width_s / per_bin as f64;
    let mut channel = Vec::with_capacity(names.len());
    for k in 0..names.len() {
        let mut mean = vec![0.0; grid.count];
        for p in 0..tprf.pixels.count() {
            for (m, v) in mean.iter_mut().zip(tprf.pixel_layer(k, p)) {
                *m += v / pixels as f64;
            }
        }
        let trace = sensor.scope_trace(grid.start_s(), grid.width_s(), &mean)?;
        let fine: Vec<f64> = (0..record.bins * per_bin)
            .map(|j| {
                let a = record.start_s + j as f64 * fine_width;
                trace.mean_over(a, a + fine_width) / per_bin as f64
            })
            .collect();
        channel.push(fine);
    }
    let layers = vec![channel];
    let sum = tprf.total_sum();
    Ok(Expected {
        per_bin,
        layer_names: names,
        total: totals(&layers),
        layers,
        relative_std_error: vec![relative(sum, tprf.total_sum_variance())],
    })
}
