//! Path-tracer throughput on scenes/cornell-box.json: paths per second and rays per second,
//! beside a baseline of bare closest-hit ray casts through the same BVH in the same run.
//!
//! `cargo bench --bench cornell`; the figures are written up in BENCHMARKS.md.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use tprf::geometry::{Ray, Vec3};
use tprf::random::SampleRng;
use tprf::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};

const SAMPLES_PER_PIXEL: u64 = 256;

fn cornell(c: &mut Criterion) {
    let scene =
        tprf::scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.json"))
            .expect("scene");
    let settings = RenderSettings {
        samples: SAMPLES_PER_PIXEL,
        seed: 1,
        max_bounces: 8,
        max_depth: DEFAULT_MAX_DEPTH,
        ..Default::default()
    };
    // The work is deterministic for a fixed seed, so one render counts it exactly.
    let (_, stats) = render(&scene, Method::Path, &settings, &|_| {}).unwrap();
    let rays = stats.rays + stats.shadow_rays;
    eprintln!(
        "per render: {} paths, {} closest-hit rays, {} shadow rays",
        stats.paths, stats.rays, stats.shadow_rays
    );

    let mut group = c.benchmark_group("cornell-box");
    group.sample_size(10);
    group.throughput(Throughput::Elements(stats.paths));
    group.bench_function("render/paths", |b| {
        b.iter(|| black_box(render(&scene, Method::Path, &settings, &|_| {}).unwrap()))
    });
    group.throughput(Throughput::Elements(rays));
    group.bench_function("render/rays", |b| {
        b.iter(|| black_box(render(&scene, Method::Path, &settings, &|_| {}).unwrap()))
    });

    // Baseline: the same number of closest-hit casts from random points inside the box in random
    // directions, on one thread, with no shading, binning or sampling around them.
    let casts = 200_000u64;
    let rays: Vec<Ray> = (0..casts)
        .map(|i| {
            let mut rng = SampleRng::new(3, 0, i);
            let o =
                Vec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 1.8 - Vec3::splat(0.9);
            let d = Vec3::new(
                rng.next_f64() - 0.5,
                rng.next_f64() - 0.5,
                rng.next_f64() - 0.5,
            )
            .normalize();
            Ray::new(o, d)
        })
        .collect();
    group.throughput(Throughput::Elements(casts));
    group.bench_function("baseline/closest-hit-1-thread", |b| {
        b.iter(|| {
            rays.iter()
                .filter(|r| scene.closest_hit(r, f64::INFINITY).is_some())
                .count()
        })
    });
    group.finish();
}

criterion_group!(benches, cornell);
criterion_main!(benches);
