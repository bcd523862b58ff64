//! A TMF8820 for synthetic sweeps, shared by the tests that hide a truth in one: the preset with
//! its bin width and zone offsets moved, its light envelope the preset's sampled one on the
//! truth's bins (so a reference histogram of it is the same envelope on the bin scale), and the
//! capture header and frames such a sweep is written with.

use std::collections::BTreeMap;
use tprf::capture::{BinWidth, HistogramFrame, HistogramHeader, RecordParameters};
use tprf::sensor::Readout;
use tprf::sensor::light::{LightEnvelope, SampledEnvelope};

/// The truth's sensor: the preset's bin width times `width_factor`, its offsets plus
/// `offset_shift_bins`. Returns it, its width, its offsets and the envelope's masses.
pub fn reference_sensor(
    width_factor: f64,
    offset_shift_bins: f64,
) -> (tprf::sensor::Sensor, f64, Vec<f64>, Vec<f64>) {
    let mut sensor = tprf::sensor::load_sensor("tmf8820").unwrap().sensor;
    let LightEnvelope::Sampled(light) = &sensor.light else {
        panic!("the preset's light is sampled")
    };
    let mass = light.mass.clone();
    let Readout::Histogram {
        bin_width_s,
        zero_offset_bins,
        ..
    } = &mut sensor.readout
    else {
        panic!("the preset is a histogram sensor")
    };
    *bin_width_s *= width_factor;
    for o in zero_offset_bins.iter_mut() {
        *o += offset_shift_bins;
    }
    let (width, offsets) = (*bin_width_s, zero_offset_bins.clone());
    sensor.light = LightEnvelope::Sampled(SampledEnvelope::new(0.0, width, &mass).unwrap());
    (sensor, width, offsets, mass)
}

/// The header of a synthetic TMF8820 capture (9 zones of 128 bins, width uncalibrated).
pub fn header() -> HistogramHeader {
    HistogramHeader {
        resource: "test:synthetic".into(),
        sensor_model: "tmf8820".into(),
        bins: 128,
        bin_width: BinWidth::Uncalibrated,
        zones: 9,
        zone_grid: Some([3, 3]),
        reference: true,
        frames_requested: None,
    }
}

/// A frame of sensed zones with the envelope as its reference channel.
pub fn frame(
    zones: Vec<Vec<f64>>,
    mass: &[f64],
    pose: Option<[[f64; 4]; 4]>,
    values: BTreeMap<String, f64>,
) -> HistogramFrame {
    HistogramFrame {
        index: 0,
        acquired_utc: None,
        zones,
        reference: Some(mass.iter().map(|m| (m * 1e5).round()).collect()),
        on_chip: Vec::new(),
        temperature_c: None,
        parameters: RecordParameters { pose, values },
    }
}
