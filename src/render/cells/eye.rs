//! What the eye sees of each bounce's radiosity R_k: bounce 2 gathered at each eye sample's own
//! point straight from the lights; bounce k + 1 gathered from the patches' R_k (or, for the first
//! bounces, their quarters') at the gather samples; or, where those kernels would not fit in
//! memory, R_k read off the patch each eye sample lands on.

use super::eye_samples::eye_samples;
use super::gather::{self, PixelGather};
use super::grid::active_range;
use super::kernel::DelayKernel;
use super::leaves::quarters_of;
use super::patches::{Side, Tessellation};
use super::plan::{gather_fits, gather_grid};
use super::second_bounce::second_bounce_from_point_lights;
use super::{Context, GATHER_SPLITS};
use crate::render::{PhaseClock, RenderStats};
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;

/// The gathers of bounces 3 and up, kept for every iteration where they fit.
pub(super) struct EyeGathers {
    /// The patches' quarters (none under an area light): I_2 is gathered at their centres for
    /// point lights, and bounces 3 and 4 are gathered from their own R_2 and R_3 where that fits.
    pub quarters: Vec<Side>,
    /// Gather kernels per pixel from the patches, and from their quarters, where they fit.
    patch_points: Option<Vec<PixelGather>>,
    pub quarter_points: Option<Vec<PixelGather>>,
}

impl EyeGathers {
    /// Gather samples for bounces 3 and up: a quarter of the eye grid per side (see
    /// GATHER_GRID_MIN), refined near other surfaces. Their kernels are summed per pixel and kept
    /// for every iteration (a stiff scene's hundred bounces do not each pay for the refinement)
    /// when a bound on their size fits in an eighth of the memory limit; otherwise each eye
    /// sample reads the radiosity of the patch it lands on.
    pub fn new(cx: &Context, tess: &Tessellation, stats: &mut RenderStats) -> Self {
        let (scene, sides, settings) = (cx.scene, cx.sides, cx.settings);
        let (grid_len, w) = (cx.grid.len, cx.grid.w);
        let gather_samples = eye_samples(
            scene,
            tess,
            gather_grid(settings.eye_grid),
            GATHER_SPLITS,
            stats,
        );
        let quarters: Vec<Side> = if cx.area_lit {
            Vec::new()
        } else {
            sides.iter().flat_map(quarters_of).collect()
        };
        let fits = |senders: &[Side]| gather_fits(senders, &gather_samples, w, settings);
        let patch_points = fits(sides)
            .then(|| gather::gather_points(scene, sides, sides, &gather_samples, grid_len, w));
        let quarter_points = (!quarters.is_empty() && patch_points.is_some() && fits(&quarters))
            .then(|| gather::gather_points(scene, sides, &quarters, &gather_samples, grid_len, w));
        EyeGathers {
            quarters,
            patch_points,
            quarter_points,
        }
    }

    /// No gathers: for a render that stops at bounce 1, whose later bounces nobody gathers.
    pub fn none() -> Self {
        EyeGathers {
            quarters: Vec::new(),
            patch_points: None,
            quarter_points: None,
        }
    }

    /// The last bounce the eye's layers hold once [`Self::see`] has seen R_k: the gathers of R_k
    /// are bounce k + 1; read off the patches, R_k is bounce k; and under point lights the
    /// first step gathers bounce 2 straight from the lights.
    pub fn seen_through(&self, cx: &Context, k: usize) -> usize {
        if self.patch_points.is_some() {
            k + 1
        } else if cx.area_lit {
            k
        } else {
            k.max(2)
        }
    }

    /// Add what the eye sees of bounce `k`'s radiosity to `eye_layers`: from `radiosity` (per
    /// side), or from the quarters' `quarter_irradiance` where the last transfer kept one.
    /// Bounce 1 was done exactly by the direct light.
    #[allow(clippy::too_many_arguments)]
    pub fn see(
        &self,
        cx: &Context,
        k: usize,
        radiosity: &[f64],
        quarter_irradiance: Option<Vec<f64>>,
        eye_layers: &mut [Vec<f64>],
        stats: &mut RenderStats,
        clock: &mut PhaseClock,
    ) {
        let grid_len = cx.grid.len;
        if k == 1 && !cx.area_lit {
            let layer = &mut eye_layers[cx.layer_of(2)];
            second_bounce_from_point_lights(
                cx.scene,
                cx.sides,
                &cx.lit_senders,
                &cx.samples,
                cx.grid.origin_m,
                grid_len,
                cx.grid.w,
                layer,
                stats,
            );
            clock.lap(&mut stats.phases, "bounce 2 at the eye");
        }
        if let (Some(mut r), Some(points)) = (quarter_irradiance, &self.quarter_points) {
            // Bounces 3 and 4 from the quarters' own R_2 and R_3.
            r.par_chunks_mut(grid_len).enumerate().for_each(|(i, h)| {
                let albedo = self.quarters[i].albedo;
                h.iter_mut().for_each(|x| *x *= albedo);
            });
            let active: Vec<std::ops::Range<usize>> =
                r.par_chunks(grid_len).map(active_range).collect();
            gather::gather(
                points,
                &r,
                &active,
                grid_len,
                &mut eye_layers[cx.layer_of(k + 1)],
            );
        } else if let Some(points) = &self.patch_points {
            if k >= 2 || cx.area_lit {
                let active: Vec<std::ops::Range<usize>> =
                    radiosity.par_chunks(grid_len).map(active_range).collect();
                let layer = &mut eye_layers[cx.layer_of(k + 1)];
                gather::gather(points, radiosity, &active, grid_len, layer);
            }
        } else if k >= 3 || (k == 2 && cx.area_lit) {
            let layer = &mut eye_layers[cx.layer_of(k)];
            for s in &cx.samples {
                let r = &radiosity[s.side * grid_len..(s.side + 1) * grid_len];
                let spread = s.distance_change_a.hypot(s.distance_change_b);
                let kernel = DelayKernel::new(s.distance_m, spread, cx.grid.w, grid_len);
                kernel.apply(
                    r,
                    active_range(r),
                    s.weight * FRAC_1_PI,
                    &mut layer[s.pixel * grid_len..(s.pixel + 1) * grid_len],
                );
            }
        }
        clock.lap(&mut stats.phases, "gathers");
    }
}
