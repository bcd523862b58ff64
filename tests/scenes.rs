//! Every example scene loads and renders, and results do not depend on the number of threads.

mod common;

use common::{load, render_with, repo_path};
use tprf::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};

fn example_scenes() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(repo_path("scenes"))
        .expect("scenes/ folder")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    names.sort();
    names
}

#[test]
fn every_example_scene_loads_and_renders_to_finite_non_negative_values() {
    let names = example_scenes();
    for required in ["plane.json", "corner.json", "cornell-box.json"] {
        assert!(
            names.iter().any(|n| n == required),
            "scenes/{required} is missing"
        );
    }
    for name in &names {
        let scene = load(&format!("scenes/{name}"));
        assert!(
            !scene.description.is_empty(),
            "{name} has no one-line description"
        );
        let samples = (16_384 / scene.eye.layout.count() as u64).max(8);
        let tprf = render_with(&scene, samples, 9, scene.defaults.max_bounces);
        for (layer, values) in tprf.layers.iter().enumerate() {
            assert!(
                values.iter().all(|v| v.is_finite() && *v >= 0.0),
                "{name}: bad value in layer {layer}"
            );
        }
        assert!(
            tprf.total.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{name}: bad total"
        );
        assert!(tprf.total_sum() > 0.0, "{name}: no light reached the eye");
        // The total is the sum of the layers, bin by bin.
        for i in 0..tprf.total.len() {
            let sum: f64 = tprf.layers.iter().map(|l| l[i]).sum();
            assert!(
                (sum - tprf.total[i]).abs() <= 1e-12 * tprf.total[i].abs().max(1e-300),
                "{name}: bin {i}"
            );
        }
    }
}

fn render_in_pool(threads: usize, scene: &tprf::scene::Scene, samples: u64) -> tprf::tprf::Tprf {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let settings = RenderSettings {
        samples,
        seed: 42,
        max_bounces: 4,
        max_depth: DEFAULT_MAX_DEPTH,
        ..Default::default()
    };
    pool.install(|| render(scene, Method::Path, &settings, &|_| {}).unwrap().0)
}

#[test]
fn output_is_bit_identical_for_one_and_two_threads() {
    // The corner (one pixel, many work items per pixel) and the Cornell box (many pixels, area light).
    for (name, samples) in [
        ("scenes/corner.json", 20_000),
        ("scenes/cornell-box.json", 16),
    ] {
        let scene = load(name);
        let one = render_in_pool(1, &scene, samples);
        let two = render_in_pool(2, &scene, samples);
        let bits = |t: &tprf::tprf::Tprf| -> Vec<u64> {
            let values = t.layers.iter().flatten().chain(&t.total);
            let errors = t.layer_error.iter().flatten().chain(&t.total_error);
            values
                .map(|v| v.to_bits())
                .chain(errors.map(|e| u64::from(e.to_bits())))
                .collect()
        };
        assert_eq!(
            bits(&one),
            bits(&two),
            "{name}: results differ between 1 and 2 threads"
        );
        assert!(one.total_sum() > 0.0);
    }
}

#[test]
fn different_seeds_give_different_but_consistent_estimates() {
    let scene = load("scenes/corner.json");
    let a = render_in_pool(2, &scene, 50_000);
    let b = {
        let settings = RenderSettings {
            samples: 50_000,
            seed: 43,
            max_bounces: 4,
            max_depth: DEFAULT_MAX_DEPTH,
            ..Default::default()
        };
        render(&scene, Method::Path, &settings, &|_| {}).unwrap().0
    };
    assert_ne!(a.total, b.total);
    let z =
        (a.total_sum() - b.total_sum()) / (a.total_sum_variance() + b.total_sum_variance()).sqrt();
    assert!(
        z.abs() < 4.5,
        "two seeds disagree by {z:.2} standard errors"
    );
}
