//! Sensor-model throughput: a 10^6-bin TPRF through the `scope-photodiode` preset, and a 9-zone
//! 128-bin TMF8820 frame through `tmf8820`, beside a baseline in the same run (one pass that
//! scales every bin of the same 10^6-bin TPRF, the least any sensor model must do).
//!
//! `cargo bench --bench sensor`; the figures are written up in BENCHMARKS.md.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tprf::sensor::load_sensor;
use tprf::tprf::TimeAxis;

const BINS: usize = 1_000_000;

/// A plane-like decay starting at 3 ns on 10 ps bins (10 us window): values per joule emitted.
fn long_tprf() -> (Vec<f64>, TimeAxis) {
    let grid = TimeAxis::from_seconds(0.0, 1e-11, BINS);
    let values = (0..BINS)
        .map(|i| {
            let t = grid.centre_s(i);
            if t < 3e-9 {
                0.0
            } else {
                1e-3 * (3e-9 / t).powi(5)
            }
        })
        .collect();
    (values, grid)
}

fn sensor(c: &mut Criterion) {
    let (values, grid) = long_tprf();
    let scope = load_sensor("scope-photodiode").expect("preset").sensor;
    let tmf = load_sensor("tmf8820").expect("preset").sensor;
    // 9 zones over 128 bins of a 0.2 m plane: fine bins of 1/16 of the sensor's.
    let w = tmf8820_width(&tmf);
    let zone_grid = TimeAxis::from_seconds(1.3e-9, w / 16.0, 64);
    let zone: Vec<f64> = (0..64).map(|i| (-(i as f64) / 10.0).exp()).collect();
    let zones: Vec<&[f64]> = (0..9).map(|_| zone.as_slice()).collect();

    let mut group = c.benchmark_group("sensor");
    group.sample_size(10);
    group.bench_function("baseline: scale 10^6 bins", |b| {
        b.iter(|| {
            let k = black_box(3.0);
            black_box(values.iter().map(|v| v * k).collect::<Vec<f64>>())
        })
    });
    group.bench_function("scope-photodiode: 10^6-bin TPRF", |b| {
        b.iter(|| {
            black_box(
                scope
                    .sense_bins(&[values.as_slice()], &grid, "pixel")
                    .unwrap(),
            )
        })
    });
    group.bench_function("tmf8820: 9-zone 128-bin frame", |b| {
        b.iter(|| black_box(tmf.sense_bins(&zones, &zone_grid, "zone").unwrap()))
    });
    group.finish();
}

fn tmf8820_width(s: &tprf::sensor::Sensor) -> f64 {
    match &s.readout {
        tprf::sensor::Readout::Histogram { bin_width_s, .. } => *bin_width_s,
        _ => 1e-10,
    }
}

criterion_group!(benches, sensor);
criterion_main!(benches);
