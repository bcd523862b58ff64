//! Comparing one 128-bin, 9-zone TMF8820 record against already rendered zone TPRFs
//! (`compare::record::compare_histograms`: the sensor's expectation on 16x finer bins, then the
//! Poisson fit of gain, floor and sub-bin offset and the scores, per zone), beside a baseline in
//! the same run: the tmf8820 sensor's own noise-free histogram of the same TPRFs, which any
//! comparison must compute at least once.
//!
//! `cargo bench --bench compare`; the figures are written up in BENCHMARKS.md.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tprf::compare::nuisance::FitSettings;
use tprf::compare::record::compare_histograms;
use tprf::sensor::{Readout, load_sensor};
use tprf::tprf::TimeAxis;

fn compare(c: &mut Criterion) {
    let mut sensor = load_sensor("tmf8820").expect("preset").sensor;
    let w = match &mut sensor.readout {
        Readout::Histogram {
            bin_width_s,
            pile_up,
            ..
        } => {
            *pile_up = false;
            *bin_width_s
        }
        _ => unreachable!("tmf8820 is a histogram sensor"),
    };
    // Zone TPRFs of a plane-like return on bins of 1/16 of the sensor's.
    let grid = TimeAxis::from_seconds(1.2e-9, w / 16.0, 160);
    let zones: Vec<Vec<f64>> = (0..9)
        .map(|z| {
            (0..160)
                .map(|i| {
                    let x = i as f64 - 3.0 - 0.7 * z as f64;
                    if x < 0.0 {
                        0.0
                    } else {
                        1e9 * (-x / 12.0).exp()
                    }
                })
                .collect()
        })
        .collect();
    let pixels: Vec<&[f64]> = zones.iter().map(|z| z.as_slice()).collect();
    let expected = sensor.sense_bins(&pixels, &grid, "zone").unwrap().expected;
    // The "measurement": the expectation at a gain and floor (the fit's work does not depend on
    // the noise, only on the record's shape).
    let measured: Vec<Vec<f64>> = expected
        .iter()
        .map(|h| h.iter().map(|v| 2.0 * v + 5.0).collect())
        .collect();
    let settings = FitSettings::default();
    let mut group = c.benchmark_group("compare");
    group.bench_function("tmf8820 record, 9 zones: fit and score", |b| {
        b.iter(|| {
            black_box(
                compare_histograms(&measured, &pixels, &grid, &sensor, 16, &settings).unwrap(),
            )
        })
    });
    group.bench_function("baseline: the sensor's histogram of the same TPRFs", |b| {
        b.iter(|| black_box(sensor.sense_bins(&pixels, &grid, "zone").unwrap()))
    });
    let fine = tprf::compare::record::fine_histogram_sensor(&sensor, 16).unwrap();
    group.bench_function("part: the sensor's expectation on 16x finer bins", |b| {
        b.iter(|| black_box(fine.sense_bins(&pixels, &grid, "zone").unwrap()))
    });
    group.finish();
}

criterion_group!(benches, compare);
criterion_main!(benches);
