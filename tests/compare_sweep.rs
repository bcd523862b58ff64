//! `compare::sweep` against histograms made by the sensor pipeline (not by the sweep's own
//! model): a known bin width and per-zone zero offsets in the tmf8820 preset, its own light
//! envelope, plane-like zone TPRFs at several distances, known gains and floors. The global fit
//! must give the width and offsets back; bad records are refused by record and channel.

use tprf::compare::sweep::{
    Response, SweepChannel, SweepError, SweepRecord, SweepSettings, fit_sweep, score_records,
};
use tprf::sensor::light::{LightEnvelope, SampledEnvelope};
use tprf::sensor::{Readout, Sensor, load_sensor};
use tprf::tprf::TimeAxis;

const TRUE_WIDTH_S: f64 = 93.0e-12;
const TRUE_OFFSETS: [f64; 3] = [-1.3, -0.4, 0.55];

/// The preset with three zones, the true width and offsets, no pile-up, no afterpulses.
fn sensor() -> (Sensor, Vec<f64>) {
    let mut s = load_sensor("tmf8820").unwrap().sensor;
    if let Readout::Histogram {
        bin_width_s,
        zero_offset_bins,
        pile_up,
        afterpulse_probability,
        ..
    } = &mut s.readout
    {
        *bin_width_s = TRUE_WIDTH_S;
        *zero_offset_bins = TRUE_OFFSETS.to_vec();
        *pile_up = false;
        *afterpulse_probability = 0.0;
    }
    // The light's samples, one per bin: the same numbers on the bin scale for the fit.
    let LightEnvelope::Sampled(env) = &s.light else {
        panic!("the preset's light is sampled")
    };
    let values = env.mass.clone();
    s.light = LightEnvelope::Sampled(SampledEnvelope::new(0.0, TRUE_WIDTH_S, &values).unwrap());
    (s, values)
}

/// A zone of a plane at `d`: paths from 2 d to 2 d (1 + spread), rising linearly, on 1 mm bins.
fn zone_tprf(d: f64, spread: f64) -> (Vec<f64>, TimeAxis) {
    let grid = TimeAxis::from_path_m(2.0 * d - 0.002, 0.001, 80);
    let bins = (0..80)
        .map(|k| {
            let path = grid.bin_start_m(k) + 0.0005;
            let x = (path - 2.0 * d) / (2.0 * d * spread);
            if (0.0..1.0).contains(&x) {
                1.0 + x
            } else {
                0.0
            }
        })
        .collect();
    (bins, grid)
}

fn sweep_records() -> Vec<SweepRecord> {
    let (sensor, values) = sensor();
    let light = SampledEnvelope::new(0.0, 1.0, &values).unwrap();
    [0.12, 0.18, 0.24, 0.30, 0.36]
        .iter()
        .enumerate()
        .map(|(i, &d)| {
            let tprfs: Vec<(Vec<f64>, TimeAxis)> = [0.01, 0.03, 0.06]
                .iter()
                .map(|&s| zone_tprf(d, s))
                .collect();
            let grid = tprfs[0].1;
            let pixels: Vec<&[f64]> = tprfs.iter().map(|t| t.0.as_slice()).collect();
            let expected = sensor
                .sense_bins(&pixels, &grid.in_seconds(), "zone")
                .unwrap()
                .expected;
            let channels = expected
                .iter()
                .zip(&tprfs)
                .enumerate()
                .map(|(z, (h, t))| {
                    let peak = h.iter().cloned().fold(0.0, f64::max);
                    let (gain, floor) = (5e4 / peak * (1.0 + 0.1 * z as f64), 30.0 + i as f64);
                    SweepChannel {
                        tprf: t.0.clone(),
                        measured: h.iter().map(|v| gain * v + floor).collect(),
                    }
                })
                .collect();
            SweepRecord {
                label: format!("record {i}"),
                value: d,
                grid: grid.in_seconds(),
                channels,
                light: light.clone(),
                geometry: Vec::new(),
            }
        })
        .collect()
}

fn settings() -> SweepSettings {
    SweepSettings {
        bin_width_s: 95.0e-12,
        offsets_bins: vec![-1.0, 0.0, 0.0],
        cycles: None,
        scale_relative_to: None,
        response: Response::Reference,
        return_fraction: 0.01,
        max_iterations: 50,
        offset_scan_bins: (-2.0, 2.0),
        scan_stride: 1,
        geometry_parameters: 0,
    }
}

#[test]
fn the_unit_timing_comes_back_from_sensor_made_histograms() {
    let records = sweep_records();
    let refs: Vec<&SweepRecord> = records.iter().collect();
    let fit = fit_sweep(&refs, &settings()).unwrap();
    let g = &fit.globals;
    let report = format!(
        "width {} ps, offsets {:?}, deviance {}",
        g.bin_width_s * 1e12,
        g.offsets_bins,
        fit.deviance
    );
    eprintln!("{report}");
    // The sensor integrates each 1 mm TPRF bin as a box, the fit as a point at its centre: the
    // difference is far below these tolerances (1e-5 of the width, 5e-4 bins; measured 5e-7 and 5e-5).
    assert!(
        (g.bin_width_s / TRUE_WIDTH_S - 1.0).abs() < 1e-5,
        "{report}"
    );
    for (o, t) in g.offsets_bins.iter().zip(TRUE_OFFSETS) {
        assert!((o - t).abs() < 5e-4, "{report}");
    }
    for s in score_records(&refs, g, 0.01).iter().flatten() {
        assert!(s.metrics.pearson_r > 0.99999, "{s:?}");
        assert!(s.metrics.peak_error_bins.abs() < 0.01, "{s:?}");
    }
    assert!(fit.warnings.is_empty(), "{:?}", fit.warnings);
}

#[test]
fn bad_records_are_refused_by_record_and_channel() {
    let mut records = sweep_records();
    records[2].channels[1].measured[40] = f64::NAN;
    let refs: Vec<&SweepRecord> = records.iter().collect();
    let err = fit_sweep(&refs, &settings()).unwrap_err();
    assert!(
        matches!(&err, SweepError::Record { record: 2, .. })
            && err.to_string().contains("channel 1 bin 40"),
        "{err}"
    );
    let mut records = sweep_records();
    records[1].channels.pop();
    let refs: Vec<&SweepRecord> = records.iter().collect();
    let err = fit_sweep(&refs, &settings()).unwrap_err().to_string();
    assert!(
        err.contains("record 1") && err.contains("2 channels"),
        "{err}"
    );
    assert!(matches!(
        fit_sweep(&[], &settings()),
        Err(SweepError::Empty)
    ));
}
