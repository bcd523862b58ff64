//! Helpers shared by the integration tests: load or parse scenes, render, and score against truth.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use tprf::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};
use tprf::scene::Scene;
use tprf::tprf::Tprf;

pub fn repo_path(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

pub fn load(relative: &str) -> Scene {
    let path = repo_path(relative);
    tprf::scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

pub fn parse(text: &str) -> Scene {
    tprf::scene::parse(Path::new("inline-test-scene.json"), text).unwrap_or_else(|e| panic!("{e}"))
}

pub fn render_with(scene: &Scene, samples: u64, seed: u64, max_bounces: usize) -> Tprf {
    let settings = RenderSettings {
        samples,
        seed,
        max_bounces,
        max_depth: DEFAULT_MAX_DEPTH,
        ..Default::default()
    };
    render(scene, Method::Path, &settings, &|_| {})
        .expect("render")
        .0
}

/// Per-bin z scores of `estimate` against `truth` using the estimate's own variance.
/// Bins where the truth is zero must be exactly zero in the estimate (no light can land there);
/// bins with truth but no variance (no sample landed) are reported as infinite z. Bins whose truth
/// is below 1e-3 of the largest are left out of the z scores (too few samples fall there for
/// their variance estimate to mean anything) but still count in the L1 error.
pub struct Score {
    pub max_abs_z: f64,
    pub chi_square: f64,
    pub dof: usize,
    pub relative_l1: f64,
    pub stray_bins: usize,
}

pub fn score(estimate: &[f64], variance: &[f64], truth: &[f64]) -> Score {
    let mut s = Score {
        max_abs_z: 0.0,
        chi_square: 0.0,
        dof: 0,
        relative_l1: 0.0,
        stray_bins: 0,
    };
    let mut l1 = 0.0;
    let mut mass = 0.0;
    let floor = 1e-3 * truth.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    for ((&e, &v), &t) in estimate.iter().zip(variance).zip(truth) {
        l1 += (e - t).abs();
        mass += t.abs();
        if t == 0.0 {
            if e != 0.0 {
                s.stray_bins += 1;
            }
            continue;
        }
        if t.abs() < floor {
            continue;
        }
        let z = if v > 0.0 {
            (e - t) / v.sqrt()
        } else {
            f64::INFINITY
        };
        s.max_abs_z = s.max_abs_z.max(z.abs());
        s.chi_square += z * z;
        s.dof += 1;
    }
    s.relative_l1 = l1 / mass;
    s
}

/// z score of a pixel's window sum against `truth_sum`, from the renderer's own variance of that sum.
pub fn sum_z(tprf: &tprf::tprf::Tprf, pixel: usize, truth_sum: f64) -> f64 {
    let sum: f64 = tprf.pixel_total(pixel).iter().sum();
    (sum - truth_sum) / tprf.pixel_sum_variance[pixel].sqrt()
}

impl Score {
    /// No bin beyond `z_limit` standard errors, and the chi-square within 5 of its own standard
    /// deviations (sqrt(2 dof)) of its mean (dof): both false-alarm rates are below 1e-4 here.
    pub fn assert_consistent(&self, z_limit: f64, what: &str) {
        assert_eq!(
            self.stray_bins, 0,
            "{what}: energy in bins the truth says are empty"
        );
        assert!(
            self.max_abs_z < z_limit,
            "{what}: a bin is {:.2} standard errors off",
            self.max_abs_z
        );
        let dof = self.dof as f64;
        let chi_z = (self.chi_square - dof) / (2.0 * dof).sqrt();
        assert!(
            chi_z.abs() < 5.0,
            "{what}: chi-square {:.1} for {} bins ({chi_z:.2} sigma)",
            self.chi_square,
            self.dof
        );
    }
}
