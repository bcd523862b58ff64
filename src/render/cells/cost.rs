//! What a cells render will cost, estimated from its plan without running it: the work of each
//! phase counted from the scene's patch sides, samples, lights and time bins, times a rate per
//! unit of work measured on the project's 2-core test machine (see each rate), scaled to the
//! workers that will run it. The series' length is not known ahead: it is estimated from the
//! contraction of the transfer on a tessellation four times coarser (a sixteenth of the sides),
//! and the progress of a render says how many bounces are left as it runs.

use super::EyeSample;
use super::links;
use super::patches::Side;
use crate::render::RenderStats;
use crate::scene::Scene;
use rayon::prelude::*;

// Seconds per unit of work on 2 workers, measured on the 2-core machine the tests run on
// (2026-12-22, corner, Cornell box, white box, two rooms, plane and TMF8820 plane at several
// cell sizes and eye grids, `tprf render --method cells --json` phase_seconds): each fits its
// phase in those runs within a factor of about 3.
/// Per shadow ray of bounces 0-1 (the eye's direct samples times the lights they test, and the
/// patches' own direct samples): 3e-7 (Cornell box) to 1e-6 (plane).
const SECONDS_PER_SHADOW_RAY: f64 = 6e-7;
/// Per pair of patch sides facing each other, linked (visibility and form factor).
const SECONDS_PER_LINK: f64 = 4e-7;
/// Per (gather sample, sender side or quarter in front of it) kernel built.
const SECONDS_PER_KERNEL: f64 = 1.5e-6;
/// Per receiver of bounce 2 gathered from point lights: an eye sample (4e-4 to 8e-4) ...
const SECONDS_PER_BOUNCE2_EYE_SAMPLE: f64 = 6e-4;
/// ... and a patch quarter (2e-4 to 4e-4).
const SECONDS_PER_BOUNCE2_QUARTER: f64 = 3e-4;
/// Per facing pair and time bin of one transfer.
const SECONDS_PER_TRANSFER_BIN: f64 = 1e-9;
/// Per (gather sample, sender side in front of it) of one bounce's gather through kept kernels ...
const SECONDS_PER_GATHER_PAIR: f64 = 6e-8;
/// ... and per (eye sample, time bin) where the kernels were left out: about 4e-9.
const SECONDS_PER_FALLBACK_GATHER_BIN: f64 = 4e-9;
/// The workers the rates were measured with.
const RATE_WORKERS: f64 = 2.0;

/// The estimate and what it counts.
#[derive(Debug, Clone, PartialEq)]
pub struct CellsCost {
    /// Shadow rays of bounces 0 and 1.
    pub shadow_rays: u64,
    /// Pairs of patch sides the transfer links (ordered pairs facing each other).
    pub link_pairs: u64,
    /// Gather kernels built (gather samples in front of each sender side, and of its quarters
    /// where they are kept).
    pub gather_kernels: u64,
    /// Receivers of bounce 2 gathered from point lights (eye samples and patch quarters).
    pub bounce2_receivers: u64,
    /// Time bins on the solver's grid.
    pub time_bins: usize,
    /// The transfer's contraction on the coarse tessellation, and the bounces it suggests.
    pub contraction_estimate: f64,
    pub bounces_estimate: usize,
    /// Workers the seconds are for.
    pub workers: usize,
    /// Seconds up to and including bounce 1 (tessellation, direct light, links, gather kernels).
    pub before_series_s: f64,
    /// Seconds of bounce 2 (from point lights; a transfer under area lights).
    pub bounce2_s: f64,
    /// Seconds of each later bounce (a transfer and a gather).
    pub per_bounce_s: f64,
    /// The whole render: before the series, then `bounces_estimate` bounces.
    pub total_s: f64,
}

/// What the plan counted, for the estimate.
pub(super) struct Counts<'a> {
    pub scene: &'a Scene,
    pub sides: &'a [Side],
    /// The sides of the tessellation four times coarser (bounce 2's roots).
    pub coarse_sides: &'a [Side],
    pub direct_samples: u64,
    pub eye_samples: u64,
    pub gather_samples: &'a [EyeSample],
    pub gather_kept: bool,
    pub quarter_gather_kept: bool,
    pub point_light_bounce2: bool,
    pub grid_len: usize,
    pub grid_w: f64,
    pub tolerance: f64,
    pub max_iterations: usize,
}

pub(super) fn estimate(c: &Counts) -> CellsCost {
    let sides = c.sides.len() as u64;
    let point_lights = c
        .scene
        .lights
        .iter()
        .filter(|l| super::light_position(l).is_some())
        .count() as u64;
    let emitters = c.sides.iter().filter(|s| s.emitted_radiance > 0.0).count() as u64;
    let shadow_rays =
        c.direct_samples * (point_lights + emitters).max(1) + sides * 16 * point_lights;
    let link_pairs = facing_pairs(c.sides);
    let gather_pairs = if c.gather_kept {
        samples_in_front(c.sides, c.gather_samples)
    } else {
        0
    };
    let gather_kernels = if c.quarter_gather_kept { 5 } else { 1 } * gather_pairs;
    let bounce2_receivers = if c.point_light_bounce2 {
        c.eye_samples + 4 * sides
    } else {
        0
    };
    let bins = c.grid_len as f64;
    let transfer_s = link_pairs as f64 * bins * SECONDS_PER_TRANSFER_BIN;
    let gather_s = if c.gather_kept {
        gather_pairs as f64 * SECONDS_PER_GATHER_PAIR
    } else {
        c.eye_samples as f64 * bins * SECONDS_PER_FALLBACK_GATHER_BIN
    };
    let before_series_s = shadow_rays as f64 * SECONDS_PER_SHADOW_RAY
        + link_pairs as f64 * SECONDS_PER_LINK
        + gather_kernels as f64 * SECONDS_PER_KERNEL;
    let bounce2_s = if c.point_light_bounce2 {
        c.eye_samples as f64 * SECONDS_PER_BOUNCE2_EYE_SAMPLE
            + (4 * sides) as f64 * SECONDS_PER_BOUNCE2_QUARTER
    } else {
        transfer_s + gather_s
    };
    let per_bounce_s = transfer_s + gather_s;
    let contraction = coarse_contraction(c);
    let bounces = bounces_for(contraction, c.tolerance, c.max_iterations);
    let workers = rayon::current_num_threads().max(1);
    let scale = RATE_WORKERS / workers as f64;
    let later = bounces.saturating_sub(2) as f64;
    let series_s = if bounces >= 2 {
        bounce2_s + later * per_bounce_s
    } else {
        0.0
    };
    CellsCost {
        shadow_rays,
        link_pairs,
        gather_kernels,
        bounce2_receivers,
        time_bins: c.grid_len,
        contraction_estimate: contraction,
        bounces_estimate: bounces,
        workers,
        before_series_s: before_series_s * scale,
        bounce2_s: bounce2_s * scale,
        per_bounce_s: per_bounce_s * scale,
        total_s: (before_series_s + series_s) * scale,
    }
}

/// Ordered pairs of sides each in front of the other: the pairs a transfer can link.
fn facing_pairs(sides: &[Side]) -> u64 {
    sides
        .par_iter()
        .map(|a| {
            sides
                .iter()
                .filter(|b| {
                    a.normal.dot(b.center - a.center) > 0.0
                        && b.normal.dot(a.center - b.center) > 0.0
                })
                .count() as u64
        })
        .sum()
}

/// (sender, sample) pairs with the sample in front of the sender: the kernels a gather builds.
fn samples_in_front(sides: &[Side], samples: &[EyeSample]) -> u64 {
    sides
        .par_iter()
        .filter(|s| s.albedo > 0.0)
        .map(|s| {
            samples
                .iter()
                .filter(|e| s.normal.dot(e.point - s.center) > 0.0)
                .count() as u64
        })
        .sum()
}

/// The transfer's contraction on the coarse tessellation (a sixteenth of the links' work).
fn coarse_contraction(c: &Counts) -> f64 {
    if c.coarse_sides.is_empty() {
        return 0.0;
    }
    let mut stats = RenderStats::default();
    let (_, contraction) =
        links::patch_links(c.scene, c.coarse_sides, c.grid_len, c.grid_w, &mut stats);
    contraction
}

/// Bounces until a series that shrinks by `contraction` per bounce has its rest,
/// `contraction^k / (1 - contraction)` of the first bounce, below `tolerance`: at least 1 (a
/// transfer that moves no light stops after bounce 1), at most `max_iterations`.
pub(super) fn bounces_for(contraction: f64, tolerance: f64, max_iterations: usize) -> usize {
    if !(contraction > 0.0) {
        return 1;
    }
    if contraction >= 1.0 || !(tolerance > 0.0) {
        return max_iterations;
    }
    let k = (tolerance * (1.0 - contraction)).ln() / contraction.ln();
    (k.ceil().max(1.0) as usize).min(max_iterations)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_series_length_follows_the_contraction() {
        assert_eq!(bounces_for(0.0, 1e-4, 100), 1);
        assert_eq!(bounces_for(1.2, 1e-4, 100), 100);
        // 0.5^k / 0.5 <= 1e-4 from k = 15 (0.5^14 / 0.5 = 1.2e-4).
        assert_eq!(bounces_for(0.5, 1e-4, 100), 15);
        assert_eq!(bounces_for(0.999, 1e-9, 100), 100);
    }
}
