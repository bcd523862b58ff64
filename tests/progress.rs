//! The path renderer reports progress as each work item ends, spread over the render, not in
//! bursts after each batch: a progress bar fed one burst per batch after a long wait takes its
//! rate from too few steps and its estimate does not settle (it read 4 h for a 16 s render).

mod common;

use std::sync::Mutex;
use std::time::Instant;
use tprf::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};

#[test]
fn progress_arrives_while_the_render_runs() {
    let scene = common::load("scenes/plane.json");
    // 64 items of 4096 samples on one worker: one batch, so before the fix every report came
    // in one burst at the very end.
    let settings = RenderSettings {
        samples: 64 * 4096,
        seed: 1,
        max_bounces: 2,
        max_depth: DEFAULT_MAX_DEPTH,
        ..Default::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let reports: Mutex<Vec<(Instant, u64)>> = Mutex::new(Vec::new());
    let started = Instant::now();
    pool.install(|| {
        render(&scene, Method::Path, &settings, &|n| {
            reports.lock().unwrap().push((Instant::now(), n));
        })
    })
    .unwrap();
    let ended = Instant::now();
    let reports = reports.into_inner().unwrap();
    let samples: u64 = reports.iter().map(|r| r.1).sum();
    assert_eq!(samples, settings.samples, "every sample is reported once");
    assert_eq!(reports.len(), 64);
    // The first report comes after the first item, not after all of them: within the first
    // quarter of the render (an item is 1/64 of it), and the reports span most of it.
    let total = (ended - started).as_secs_f64();
    let first = (reports[0].0 - started).as_secs_f64();
    let span = (reports[63].0 - reports[0].0).as_secs_f64();
    assert!(
        first < 0.25 * total && span > 0.5 * total,
        "first report at {first:.4} s, reports spanning {span:.4} s of a {total:.4} s render"
    );
}
