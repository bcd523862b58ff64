//! Light transport: the solvers that turn a [`Scene`] into a [`Tprf`], and closed forms to check them.
//!
//! Pure computation: no files, no terminal. Progress is reported through a callback.

pub mod analytic;
mod cells;
mod emission;
mod eye;
pub use eye::{EyeSample, eye_direction};
mod path;
pub mod path_sampler;
mod pixel_sums;
pub mod sampling;

pub use cells::{CellsCost, CellsPlan, Graded, plan as cells_plan};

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
    /// Cells method: compute bounces 0 to this one and stop (the result's bound then covers the
    /// bounces not computed); `None` runs until the tolerance is met. (`tprf render
    /// --max-bounces K` sets it; the path tracer reports later bounces in the beyond layer.)
    pub last_bounce: Option<usize>,
    /// Path tracer: render only the pixels first..end (row-major), the others left at zero: a
    /// shard of a render split across processes. Each pixel's estimate is the same bits
    /// whichever shard renders it, since its samples and their reduction order are its own.
    pub pixel_range: Option<(usize, usize)>,
    /// Path tracer: how each pixel's samples are drawn (stratified by default).
    pub sampler: path_sampler::Sampler,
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
            last_bounce: None,
            pixel_range: None,
            sampler: path_sampler::Sampler::default(),
        }
    }
}

/// Work counters of one render, for throughput figures.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RenderStats {
    pub paths: u64,
    /// Closest-hit ray casts.
    pub rays: u64,
    /// Visibility tests towards lights.
    pub shadow_rays: u64,
    /// Where the wall time went, for methods that have phases.
    pub phases: Phases,
}

impl RenderStats {
    pub fn add(&mut self, other: &RenderStats) {
        self.paths += other.paths;
        self.rays += other.rays;
        self.shadow_rays += other.shadow_rays;
        for (name, seconds) in other.phases.iter() {
            self.phases.add(name, seconds);
        }
    }
}

/// Wall seconds per named phase of a render, in the order the phases first ran (a fixed
/// capacity keeps `RenderStats` a plain value; phases past it are added to the last one).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Phases {
    entries: [(&'static str, f64); Phases::CAPACITY],
    len: usize,
}

impl Phases {
    const CAPACITY: usize = 8;

    /// Add `seconds` to the phase `name`.
    pub fn add(&mut self, name: &'static str, seconds: f64) {
        if let Some(e) = self.entries[..self.len].iter_mut().find(|e| e.0 == name) {
            e.1 += seconds;
        } else if self.len < Self::CAPACITY {
            self.entries[self.len] = (name, seconds);
            self.len += 1;
        } else {
            self.entries[Self::CAPACITY - 1].1 += seconds;
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.entries[..self.len].iter().copied()
    }
}

/// Times consecutive phases of a render into `Phases`.
pub(crate) struct PhaseClock<'a> {
    started: std::time::Instant,
    /// Told of every phase as it ends, and of each bounce (see [`PhaseReport`]).
    report: &'a (dyn Fn(PhaseReport) + Sync),
}

impl<'a> PhaseClock<'a> {
    pub(crate) fn start(report: &'a (dyn Fn(PhaseReport) + Sync)) -> Self {
        PhaseClock {
            started: std::time::Instant::now(),
            report,
        }
    }

    /// Book the time since the last lap (or the start) to `name`, and report it.
    pub(crate) fn lap(&mut self, phases: &mut Phases, name: &'static str) {
        let now = std::time::Instant::now();
        let seconds = (now - self.started).as_secs_f64();
        phases.add(name, seconds);
        self.started = now;
        (self.report)(PhaseReport::Phase { name, seconds });
    }

    /// Report that bounce `k` has been scattered and seen by the eye, with what is left.
    pub(crate) fn bounce_done(&self, k: usize, left: BounceOutlook) {
        (self.report)(PhaseReport::Bounce { k, left });
    }
}

/// What a deterministic render (the cells method) reports while it runs, in order: each phase
/// as it ends (tessellation, direct light, links, gather kernels, then per bounce its gathers
/// and transfers) and each bounce as the eye has seen it. The series runs until its bound says
/// the rest is within tolerance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PhaseReport {
    Phase { name: &'static str, seconds: f64 },
    Bounce { k: usize, left: BounceOutlook },
}

/// What is left after a bounce of the cells series, in the TPRF's unit: the bound (or, where the
/// transfer does not provably contract, the estimate; infinite when there is neither) on what
/// the bounces not computed can add inside the window, what the stop rule waits for (`--tol` of
/// what the window has seen), and the bounces still to go at the rate the bound has been falling
/// (0 when the series stops here, `None` when the rate does not say).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BounceOutlook {
    pub bound: f64,
    pub target: f64,
    pub bounces_left: Option<usize>,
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
/// the last call, by the worker that finished them, as they finish (the path method; the cells
/// method reports none).
pub fn render(
    scene: &Scene,
    method: Method,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Tprf, RenderStats), RenderError> {
    render_reporting(scene, method, settings, progress, &|_| {})
}

/// [`render`], with the cells method's phases and bounces reported to `phases` as they end
/// (the path tracer reports its samples to `progress` and no phases).
pub fn render_reporting(
    scene: &Scene,
    method: Method,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
    phases: &(dyn Fn(PhaseReport) + Sync),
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
            cells::render(scene, settings, phases)
        }
    }
}
