//! The path tracer's samplers (`render::path_sampler`): the stratified (Sobol) sampler is
//! unbiased, the standard errors both samplers state match the spread between independent
//! renders, and stratification lowers the error it states.
//!
//! The check of stated against actual error: two renders with different seeds differ bin by bin
//! by a - b, whose variance is var_a + var_b if each render's stated variance is right, so
//! z = (a - b) / sqrt(var_a + var_b) has mean square 1 over the bins. Bins of one render are
//! correlated (a path adds to several), which widens the spread of that mean but not its
//! expectation; each variance is estimated from at least 64 batches, which raises the expected
//! mean square by about 64 / 62. The bounds below leave room for both.

use std::path::Path;
use tprf::render::path_sampler::Sampler;
use tprf::render::{Method, RenderSettings, render};
use tprf::scene::Scene;
use tprf::tprf::Tprf;

fn scene(name: &str) -> Scene {
    tprf::scene::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(name),
    )
    .expect("scene")
}

fn run(scene: &Scene, sampler: Sampler, samples: u64, seed: u64) -> Tprf {
    let settings = RenderSettings {
        samples,
        seed,
        sampler,
        ..RenderSettings::default()
    };
    render(scene, Method::Path, &settings, &|_| {})
        .expect("render")
        .0
}

/// Mean over bins of z^2 for the pairs of renders, and how many bins counted.
fn mean_z_squared(pairs: &[(Tprf, Tprf)]) -> (f64, usize) {
    let (mut sum, mut n) = (0.0, 0);
    for (a, b) in pairs {
        for i in 0..a.total.len() {
            let v = a.total_variance_at(i) + b.total_variance_at(i);
            if v > 0.0 {
                let z = (a.total[i] - b.total[i]) / v.sqrt();
                sum += z * z;
                n += 1;
            }
        }
    }
    (sum / n as f64, n)
}

#[test]
fn the_stated_errors_match_the_spread_between_independent_renders() {
    for (name, samples) in [("corner.json", 262_144u64), ("cornell-box.json", 256)] {
        let s = scene(name);
        for sampler in [Sampler::Sobol, Sampler::Independent] {
            let pairs: Vec<(Tprf, Tprf)> = (0..3)
                .map(|k| {
                    (
                        run(&s, sampler, samples, 2 * k + 1),
                        run(&s, sampler, samples, 2 * k + 2),
                    )
                })
                .collect();
            let (msq, bins) = mean_z_squared(&pairs);
            println!(
                "{name}, {}: mean z^2 {msq:.3} over {bins} bins",
                sampler.name()
            );
            assert!(
                (0.85..=1.2).contains(&msq),
                "{name}, {}: mean z^2 {msq:.3} over {bins} bins (1 if the stated errors are right)",
                sampler.name()
            );
        }
    }
}

#[test]
fn the_stratified_sampler_is_unbiased_and_states_a_smaller_error() {
    let s = scene("corner.json");
    let samples = 262_144;
    let (mut diff, mut var, mut stated_sobol, mut stated_independent) = (0.0, 0.0, 0.0, 0.0);
    let seeds = 4;
    for seed in 0..seeds {
        let a = run(&s, Sampler::Sobol, samples, 100 + seed);
        let b = run(&s, Sampler::Independent, samples, 200 + seed);
        assert_eq!(a.sampling.unwrap().batch, 4096);
        assert_eq!(b.sampling.unwrap().batch, 1);
        // The window's sum: its variance is the pixel's (bins of a path are correlated).
        diff += a.total.iter().sum::<f64>() - b.total.iter().sum::<f64>();
        var += a.pixel_sum_variance[0] + b.pixel_sum_variance[0];
        stated_sobol += a.total_variances().iter().sum::<f64>();
        stated_independent += b.total_variances().iter().sum::<f64>();
    }
    let z = diff / var.sqrt();
    assert!(
        z.abs() < 4.0,
        "the samplers' window sums differ by z = {z:.2}"
    );
    // Measured here: the stratified sampler's summed bin variances are about 1/2 of the
    // independent one's at this sample count; each sum is over 600 bins of variances from 64
    // batches (or 262 144 samples), so its own spread is a few per cent.
    let gain = stated_independent / stated_sobol;
    println!("window sums differ by z = {z:.2}; variance ratio independent / sobol {gain:.3}");
    assert!(gain > 1.2, "variance ratio independent / sobol {gain:.3}");
}
