//! What a cells render computes before its first bounce: the patches (culled where no light path
//! through them arrives in the window), the time grid and the memory its histograms need; and
//! `plan`, the same account for `tprf check` without rendering.

use super::cost::{self, CellsCost};
use super::direct;
use super::eye_samples::eye_samples;
use super::gather;
use super::grid::Grid;
use super::leaves::quarters_of;
use super::patches::{self, Side, Tessellation, check_supported, tessellate};
use super::{
    BOUNCE2_ROOT_FACTOR, EYE_SPLITS, EyeSample, GATHER_GRID_MIN, GATHER_SPLITS, MAX_ITERATIONS,
};
use crate::render::{RenderError, RenderSettings, RenderStats};
use crate::scene::{Light, Scene};

/// The patches of a render, bounce 2's coarser senders, the time grid and what limits which
/// paths can arrive in the window.
pub(super) struct Prepared {
    pub tess: Tessellation,
    pub bounce2_roots: Tessellation,
    pub grid: Grid,
    pub reach: patches::Reach,
}

/// Tessellate `scene` and lay out the grid, refusing a render whose histograms would exceed
/// the memory limit.
pub(super) fn prepare(scene: &Scene, settings: &RenderSettings) -> Result<Prepared, RenderError> {
    let reach = reach_of(scene);
    let tess = tessellate(scene, settings.cell_size_m, &reach);
    // Bounce 2 refines its senders where it needs to (see `second_bounce`), so it starts from
    // patches BOUNCE2_ROOT_FACTOR times larger: its cost then does not grow with the patch count.
    let bounce2_roots = tessellate(scene, BOUNCE2_ROOT_FACTOR * settings.cell_size_m, &reach);
    let grid = Grid::of(scene);
    // The histograms: irradiance and radiosity per side, and the eye's layers, all on the grid.
    let sides = tess.sides.len();
    let histogram_bytes = (2 * sides as u128
        + (settings.max_bounces as u128 + 2) * scene.eye.layout.count() as u128)
        * grid.len as u128
        * 8;
    if histogram_bytes > settings.memory_limit_bytes as u128 {
        return Err(RenderError::TooLarge(format!(
            "the cells method would need {} for its histograms ({} patch sides x {} time bins from the first emission to the \
             window end), more than the limit of {}; use larger --cell-size or wider bins, or --method path",
            crate::units::format_bytes(histogram_bytes.min(u64::MAX as u128) as u64),
            sides,
            grid.len,
            crate::units::format_bytes(settings.memory_limit_bytes)
        )));
    }
    Ok(Prepared {
        tess,
        bounce2_roots,
        grid,
        reach,
    })
}

/// Gather samples per pixel edge: a quarter of the eye grid, at least GATHER_GRID_MIN (or the
/// eye grid where that is smaller).
pub(super) fn gather_grid(eye_grid: usize) -> usize {
    (eye_grid / 4).max(eye_grid.min(GATHER_GRID_MIN))
}

/// Whether the gather kernels from `senders` to `samples` are kept: a bound on their size fits
/// in an eighth of the memory limit.
pub(super) fn gather_fits(
    senders: &[Side],
    samples: &[EyeSample],
    w: f64,
    settings: &RenderSettings,
) -> bool {
    gather::kernel_bytes_bound(senders, samples, w) <= settings.memory_limit_bytes as u128 / 8
}

/// What a cells render of `scene` with `settings` will compute and leave out, without
/// rendering: its patches (culled and graded), its samples and which gathers fit in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct CellsPlan {
    pub sides: usize,
    pub culled_patches: usize,
    pub graded: Vec<patches::Graded>,
    /// Eye samples for bounce 2 and the fallback, and the plain grid's count.
    pub eye_samples: usize,
    pub eye_samples_plain: usize,
    /// Gather samples for bounces 3 and up, and the plain gather grid's count.
    pub gather_samples: usize,
    pub gather_samples_plain: usize,
    /// Directions per pixel edge for bounces 0 and 1 at most (each pixel refines toward it
    /// until its error estimate meets the tolerance).
    pub direct_grid: usize,
    /// Whether the gather kernels from the patches, and from their quarters, fit.
    pub gather_kept: bool,
    pub quarter_gather_kept: bool,
    /// Whether bounce 2 and I_2 come straight from point lights (no area light).
    pub point_light_bounce2: bool,
    /// What the render will cost, estimated from the counts above.
    pub cost: CellsCost,
}

pub fn plan(scene: &Scene, settings: &RenderSettings) -> Result<CellsPlan, RenderError> {
    check_supported(scene)?;
    if settings.cell_size_m <= 0.0 || settings.eye_grid == 0 {
        return Err(RenderError::BadCells);
    }
    let reach = reach_of(scene);
    let tess = tessellate(scene, settings.cell_size_m, &reach);
    let mut stats = RenderStats::default();
    let w = scene.eye.axis.width_m;
    let pixels = scene.eye.layout.count();
    let samples = eye_samples(scene, &tess, settings.eye_grid, EYE_SPLITS, &mut stats);
    let g = gather_grid(settings.eye_grid);
    let gather_samples = eye_samples(scene, &tess, g, GATHER_SPLITS, &mut stats);
    let area_lit = scene.lights.iter().any(|l| matches!(l, Light::Area { .. }));
    let gather_kept = gather_fits(&tess.sides, &gather_samples, w, settings);
    let quarter_gather_kept = !area_lit && gather_kept && {
        let quarters: Vec<Side> = tess.sides.iter().flat_map(quarters_of).collect();
        gather_fits(&quarters, &gather_samples, w, settings)
    };
    let refine = direct::direct_refinement(scene, &tess, settings.eye_grid);
    let direct_samples = if refine > 1 {
        // Each pixel refines until its error estimate meets the tolerance, which cannot be known
        // without rendering: every pixel traces the grids of an eighth, a quarter, half and once
        // --eye-grid before it may settle, and the estimate lets a quarter of them go on to
        // twice --eye-grid (on the TMF8820 plane 8 of the 9 zones settle at once and the centre
        // at twice: 65 344 rays traced against this estimate's 98 112), within the cap.
        let g = settings.eye_grid;
        let before_settling = (g / 8).pow(2) + (g / 4).pow(2) + (g / 2).pow(2) + g * g;
        let tried = pixels * before_settling + pixels.div_ceil(4) * (2 * g).pow(2);
        tried.min(pixels * (g * refine).pow(2))
    } else {
        samples.len()
    };
    let coarse = tessellate(scene, BOUNCE2_ROOT_FACTOR * settings.cell_size_m, &reach);
    let grid = Grid::of(scene);
    let cost = cost::estimate(&cost::Counts {
        scene,
        sides: &tess.sides,
        coarse_sides: &coarse.sides,
        direct_samples: direct_samples as u64,
        eye_samples: samples.len() as u64,
        gather_samples: &gather_samples,
        gather_kept,
        quarter_gather_kept,
        point_light_bounce2: !area_lit,
        grid_len: grid.len,
        grid_w: grid.w,
        tolerance: settings.tolerance,
        max_iterations: MAX_ITERATIONS,
    });
    Ok(CellsPlan {
        sides: tess.sides.len(),
        culled_patches: tess.culled_patches,
        graded: tess.graded.clone(),
        eye_samples: samples.len(),
        eye_samples_plain: pixels * settings.eye_grid.pow(2),
        gather_samples: gather_samples.len(),
        gather_samples_plain: pixels * g * g,
        direct_grid: settings.eye_grid * refine,
        gather_kept,
        quarter_gather_kept,
        point_light_bounce2: !area_lit,
        cost,
    })
}

/// The lights and the window's budget of path length, for culling patches no light path through
/// which can arrive before the window ends.
fn reach_of(scene: &Scene) -> patches::Reach {
    let sources = scene
        .lights
        .iter()
        .map(|l| match *l {
            Light::Point { position, .. } | Light::Laser { position, .. } => (position, 0.0),
            Light::Area { corner, u, v, .. } => {
                let centre = corner + 0.5 * (u + v);
                (centre, 0.5 * (u + v).length().max((u - v).length()))
            }
        })
        .collect();
    patches::Reach {
        sources,
        eye: scene.eye.position,
        budget_m: scene.eye.axis.end_m() - scene.earliest_emission_m(),
    }
}
