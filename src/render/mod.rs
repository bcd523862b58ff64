//! Light transport: the solvers that turn a [`Scene`] into a [`Tprf`], and closed forms to check them.
//!
//! Pure computation: no files, no terminal. Progress is reported through a callback.

pub mod analytic;
mod cells;
mod emission;
mod eye;
mod path;
pub mod rng;
pub mod sampling;

use crate::scene::Scene;
use crate::tprf::Tprf;

/// Which solver computes the TPRF.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Time-resolved Monte Carlo path tracing with next-event estimation.
    Path,
    /// The seed's deterministic procedure on tessellated patches (Lambertian scenes).
    Cells,
}

impl Method {
    pub fn name(&self) -> &'static str {
        match self {
            Method::Path => "path",
            Method::Cells => "cells",
        }
    }
}

/// Hard cap on bounces of one path. Paths normally end earlier, by Russian roulette or by running
/// past the window; the cap only guards against scenes where neither happens (mirrors facing
/// each other at distance zero), and every path it stops is counted in the result.
pub const DEFAULT_MAX_DEPTH: usize = 100_000;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    /// Samples (eye paths) per pixel.
    pub samples: u64,
    pub seed: u64,
    /// Bounce layers reported separately; light scattered more often goes to the "beyond" layer.
    pub max_bounces: usize,
    pub max_depth: usize,
    /// Cells method: longest patch edge, metres.
    pub cell_size_m: f64,
    /// Cells method: eye directions per pixel along each side of the pixel.
    pub eye_grid: usize,
    /// Cells method: stop when the bound on the bounces still to come is below this fraction
    /// of what the eye has seen.
    pub tolerance: f64,
    /// Cells method: refuse when its working histograms would need more than this.
    pub memory_limit_bytes: u64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            samples: crate::scene::DEFAULT_SAMPLES,
            seed: 0,
            max_bounces: crate::scene::DEFAULT_MAX_BOUNCES,
            max_depth: DEFAULT_MAX_DEPTH,
            cell_size_m: 0.125,
            eye_grid: 64,
            tolerance: 1e-4,
            memory_limit_bytes: crate::scene::DEFAULT_MEMORY_LIMIT_BYTES,
        }
    }
}

/// Work counters of one render, for throughput figures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RenderStats {
    pub paths: u64,
    /// Closest-hit ray casts.
    pub rays: u64,
    /// Visibility tests towards lights.
    pub shadow_rays: u64,
}

impl RenderStats {
    pub fn add(&mut self, other: &RenderStats) {
        self.paths += other.paths;
        self.rays += other.rays;
        self.shadow_rays += other.shadow_rays;
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RenderError {
    #[error("samples per pixel must be at least 1")]
    NoSamples,
    #[error("{0}")]
    Unsupported(String),
    #[error("the cells method needs a positive cell size and eye grid")]
    BadCells,
    #[error("{0}")]
    TooLarge(String),
}

/// Whether the cells method can solve `scene`, and if not, why.
pub fn cells_supported(scene: &Scene) -> Result<(), RenderError> {
    cells::supported(scene)
}

/// Render `scene` with `method`. `progress` is called with the number of samples finished since
/// the last call (from one thread at a time).
pub fn render(
    scene: &Scene,
    method: Method,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Tprf, RenderStats), RenderError> {
    if settings.samples == 0 {
        return Err(RenderError::NoSamples);
    }
    match method {
        Method::Path => Ok(path::render(scene, settings, progress)),
        Method::Cells => {
            if !(settings.cell_size_m > 0.0) || settings.eye_grid == 0 {
                return Err(RenderError::BadCells);
            }
            cells::render(scene, settings)
        }
    }
}
