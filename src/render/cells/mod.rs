//! The seed's approximation procedure, deterministic: tessellate the interfaces into patches,
//! compute the first irradiance I_1 from the lights, then repeat R_k = S I_k (Lambertian
//! scattering, no delay) and I_{k+1} = P R_k (each patch's radiosity reaches every visible patch
//! through the exact point-to-polygon form factor, delayed by distance / c), summing what the eye
//! sees of each R_k. Stops when a bound on what the remaining bounces of this discretised transfer
//! can add inside the window is below tolerance (the gathers and the tessellation are outside it).
//!
//! Radiosity and irradiance are histograms on one time grid aligned with the eye's bins; a delay
//! lands on that grid through exact bin-overlap weights (see `kernel`), so energy is conserved.
//!
//! Where the patch-constant approximation is weakest it is refined: patches are graded down
//! toward lines where two surfaces meet (`patches`); eye and gather samples are split where
//! another surface is near what they see (`eye_samples`, `nearby`); bounce 2 is gathered at
//! each sample from the lights through refined leaves (`second_bounce`); and R_2 and R_3 are
//! kept per quarter patch for the gathers of bounces 3 and 4, since a patch's mean radiosity
//! misses the peaks beside a corner and under the light by the square of its size.
//!
//! `render` runs the phases in order, each in its own place: `plan` (tessellation and time
//! grid), `direct` (bounces 0 and 1, and I_1), `links` (the transfer P), `eye` (the gathers of
//! later bounces), `iterate` (the series), `bound` (the stop rule and the note), `grid` (the fold
//! onto the eye's bins).

mod bound;
mod cost;
mod direct;
mod emitter_cover;
mod eye;
mod eye_samples;
mod form_factor;
mod gather;
mod grid;
mod iterate;
mod kernel;
mod lattice;
mod leaves;
mod links;
mod nearby;
mod patches;
mod plan;
mod regions;
mod second_bounce;
mod twice_scattered;

use super::{PhaseClock, RenderError, RenderSettings, RenderStats};
use crate::geometry::{Ray, Vec3, surface_offset};
use crate::scene::{Light, Scene};
use crate::tprf::Tprf;
use crate::units::path_m_from_s;
use bound::{Cut, Remainder, Stop};
pub use cost::CellsCost;
use eye::EyeGathers;
use eye_samples::eye_samples;
use grid::Grid;
pub use patches::Graded;
use patches::{Side, Tessellation, check_supported};
pub use plan::{CellsPlan, plan};
use rayon::prelude::*;
use regions::RegionWalk;
use second_bounce::LitSenders;
use twice_scattered::{TwiceScattered, twice_scattered};

/// Bounce 2's sender patches are this many times the size of the solver's.
const BOUNCE2_ROOT_FACTOR: f64 = 4.0;
/// Splits of an eye sample's cell (for bounce 2) where another surface is near what it sees
/// (see `eye_samples`) ...
const EYE_SPLITS: u32 = 1;
/// ... and of a gather sample's (bounces 3 and up).
const GATHER_SPLITS: u32 = 2;
/// Gather samples per pixel edge at least (the full eye grid where it is smaller): one point
/// cannot stand for a wide field of view.
const GATHER_GRID_MIN: usize = 8;
/// Quarter receivers times sender sides at most for the quarter links of I_3 (their kernels
/// are stored for the one transfer: about 200 bytes a pair).
const QUARTER_LINK_PAIRS_MAX: usize = 1 << 20;
/// I_k is computed per quarter patch for 2 < k <= this (I_2 always is, from the lights), so
/// bounces up to QUARTER_BOUNCES + 1 are gathered from quarter radiosity (bounce 5 from quarters
/// gained 1% of its error at twice the cost on the corner).
const QUARTER_BOUNCES: usize = 3;
/// Iterations of R_{k+1} = S P R_k at most, whatever the bound says.
const MAX_ITERATIONS: usize = 100_000;

/// A direction from the eye, the surface it hits and what the eye's pixel makes of it.
pub(super) struct EyeSample {
    pixel: usize,
    weight: f64,
    point: Vec3,
    /// Side of the patch hit, facing the eye.
    side: usize,
    distance_m: f64,
    /// Change of `distance_m` across the sample's cell along its two edges.
    distance_change_a: f64,
    distance_change_b: f64,
    /// Edge vectors of the cell's footprint on the surface, for spreads of longer paths.
    /// Where the directions through the midpoints of the cell's edges meet the hit plane:
    /// along the first edge (minus, plus), then the second. Differences of a path length between
    /// them give its change across the cell exactly, not by linearising it.
    edge_points: [Vec3; 4],
    /// The same for the directions through the cell's four corners.
    corner_points: [Vec3; 4],
    /// Whether paths through this sample go on to the eye (an eye sample) or end here (a point
    /// of a patch, gathering irradiance for the patch).
    to_eye: bool,
}

impl EyeSample {
    /// Change of `eye leg + leg(point)` across the cell along its two edges, and how far the
    /// middle of its range lies from its value at the centre (the path is not linear over the
    /// cell: centring the spread on the centre value would reach outside the true range).
    fn change(&self, eye: Vec3, leg: impl Fn(Vec3) -> f64) -> (f64, f64, f64) {
        let eye_leg = |p: Vec3| if self.to_eye { (p - eye).length() } else { 0.0 };
        let total = |p: Vec3| eye_leg(p) + leg(p);
        let [am, ap, bm, bp] = self.edge_points;
        let (tam, tap, tbm, tbp) = (total(am), total(ap), total(bm), total(bp));
        let centre = total(self.point);
        let (a, b) = (tap - tam, tbp - tbm);
        let shift = 0.5 * (tam + tap) + 0.5 * (tbm + tbp) - 2.0 * centre;
        // The trapezoid reaches (|a| + |b|) / 2 below its centre; no point of the cell is that
        // early where the path has its minimum inside the cell, so shrink it to the earliest
        // path seen at the cell's centre, edges and corners.
        let earliest = self
            .corner_points
            .iter()
            .chain(&self.edge_points)
            .map(|&p| total(p))
            .fold(centre, f64::min);
        let half = 0.5 * (a.abs() + b.abs());
        let room = (centre + shift - earliest).max(0.0);
        let scale = if half > room { room / half } else { 1.0 };
        (a * scale, b * scale, shift)
    }
}

/// Whether this method can solve `scene` (Lambertian, absorbing and virtual flat surfaces, impulse
/// emission), and if not, why.
pub fn supported(scene: &Scene) -> Result<(), RenderError> {
    check_supported(scene)
}

/// What the phases of one render read: the scene and settings, the patch sides, the time grid,
/// the eye samples (for bounce 2 and the fallback gathers) and bounce 2's lit senders.
struct Context<'a> {
    scene: &'a Scene,
    settings: &'a RenderSettings,
    sides: &'a [Side],
    grid: Grid,
    samples: Vec<EyeSample>,
    lit_senders: LitSenders<'a>,
    /// Whether any light is an area light (bounce 2 and I_2 then come through the links).
    area_lit: bool,
}

impl Context<'_> {
    /// The eye layer of bounce `k`: more than `max_bounces` go to the last.
    fn layer_of(&self, k: usize) -> usize {
        k.min(self.settings.max_bounces + 1)
    }
}

pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    phases: &(dyn Fn(super::PhaseReport) + Sync),
) -> Result<(Tprf, RenderStats), RenderError> {
    check_supported(scene)?;
    let mut clock = PhaseClock::start(phases);
    let mut stats = RenderStats::default();
    let plan::Prepared {
        tess,
        bounce2_roots,
        grid,
        reach,
    } = plan::prepare(scene, settings)?;
    let twice = twice_scattered(&tess.sides, &reach);
    let lit_senders = LitSenders::new(
        scene,
        &bounce2_roots.sides,
        second_bounce::near_light_ratio(settings.eye_grid),
        &mut stats,
    );
    clock.lap(&mut stats.phases, "tessellation");
    let one_bounce = matches!(twice, TwiceScattered::Never { .. });
    // Bounce 1 alone with a refined direct grid traces its own samples: the eye grid's (split
    // near other surfaces, each tested for the gap) would serve nothing.
    let samples = if one_bounce && direct::direct_refinement(scene, &tess, settings.eye_grid) > 1 {
        Vec::new()
    } else {
        eye_samples(scene, &tess, settings.eye_grid, EYE_SPLITS, &mut stats)
    };
    let cx = Context {
        scene,
        settings,
        sides: &tess.sides,
        grid,
        samples,
        lit_senders,
        area_lit: scene.lights.iter().any(|l| matches!(l, Light::Area { .. })),
    };
    // Eye histograms per layer on the grid, folded onto the eye's bins at the end.
    let pixels = scene.eye.layout.count();
    let mut eye_layers = vec![vec![0.0; pixels * grid.len]; settings.max_bounces + 2];
    let irradiance = direct_light(&cx, &tess, &mut eye_layers, !one_bounce, &mut stats);
    clock.lap(&mut stats.phases, "direct light");
    let (mut stop, contraction) = if let TwiceScattered::Never { shortest_m } = twice {
        // Bounce 1 is all the window can hold: no transfer, no gathers, nothing left out.
        let target = settings.tolerance * grid.window_sum(&eye_layers);
        clock.bounce_done(
            1,
            super::BounceOutlook {
                bound: 0.0,
                target,
                bounces_left: Some(0),
            },
        );
        let stop = Stop {
            bound: 0.0,
            iterations: 1,
            estimated: false,
            window_exhausted: false,
            cut: Some(Cut::NoSecondScattering {
                shortest_m,
                budget_m: reach.budget_m,
            }),
        };
        (stop, f64::NAN)
    } else {
        let (links, contraction) =
            links::patch_links(scene, &tess.sides, grid.len, grid.w, &mut stats);
        clock.lap(&mut stats.phases, "links");
        let mut remainder =
            Remainder::new(&tess.sides, &cx.samples, scene.eye.position, contraction);
        // Stopping at bounce 1, the series computes only R_1 for the bound on the rest.
        let gathers = if settings.last_bounce.is_some_and(|k| k <= 1) {
            EyeGathers::none()
        } else {
            EyeGathers::new(&cx, &tess, &mut stats)
        };
        clock.lap(&mut stats.phases, "gather kernels");
        let stop = iterate::iterate(
            &cx,
            &gathers,
            &links,
            &mut remainder,
            irradiance,
            &mut eye_layers,
            &mut stats,
            &mut clock,
        );
        (stop, remainder.contraction())
    };
    if settings.last_bounce == Some(0) {
        // Bounce 1 came with bounce 0 (one pass over the eye samples); it is left out, and
        // what it held inside the window joins the bound.
        stop.bound += grid.window_sum(&eye_layers[1..2]);
        eye_layers[1].fill(0.0);
        stop.cut = stop.cut.or(Some(Cut::LastBounce { last: 0 }));
    }

    let eye = &scene.eye;
    let mut tprf = Tprf::zeros(
        eye.axis,
        eye.layout,
        eye.response.quantity(),
        settings.max_bounces,
    );
    tprf.samples_per_pixel = (settings.eye_grid * settings.eye_grid) as u64;
    grid.fold(&eye_layers, &mut tprf);
    tprf.left_out.energy_bound = stop.bound.is_finite().then_some(stop.bound);
    tprf.left_out.note = stop.note(
        tess.sides.len(),
        settings.cell_size_m,
        tess.culled_patches,
        contraction,
        tprf.quantity.unit(),
    );
    Ok((tprf, stats))
}

/// Bounce 0 (emitters seen directly) and bounce 1 (direct light at the visible point) into the
/// eye's layers, exact at each eye sample rather than averaged over its patch; returns I_1, the
/// irradiance from the lights on every patch side (empty unless `with_irradiance`: a render of
/// one bounce has no use for it).
fn direct_light(
    cx: &Context,
    tess: &Tessellation,
    eye_layers: &mut [Vec<f64>],
    with_irradiance: bool,
    stats: &mut RenderStats,
) -> Vec<f64> {
    let (layer0, rest) = eye_layers.split_at_mut(1);
    direct::eye_direct(
        cx.scene,
        tess,
        &cx.samples,
        cx.settings.eye_grid,
        &cx.grid,
        cx.settings.tolerance,
        &mut layer0[0],
        &mut rest[cx.layer_of(1) - 1],
        stats,
    );
    if !with_irradiance {
        return Vec::new();
    }
    let grid_len = cx.grid.len;
    let walk = RegionWalk::new(cx.scene);
    let mut irradiance: Vec<f64> = vec![0.0; cx.sides.len() * grid_len];
    irradiance
        .par_chunks_mut(grid_len)
        .enumerate()
        .for_each(|(j, out)| {
            let side = &cx.sides[j];
            if side.albedo > 0.0 {
                direct::direct_on_side(
                    cx.scene,
                    &walk,
                    cx.sides,
                    side,
                    (cx.grid.origin_m, cx.grid.w),
                    out,
                );
            }
        });
    irradiance
}

/// Emission delay of the area lights, metres (`check_supported` makes sure they share one: a
/// patch side does not record which light it belongs to).
pub(super) fn area_light_delay_m(scene: &Scene) -> f64 {
    scene
        .lights
        .iter()
        .find(|l| matches!(l, Light::Area { .. }))
        .map_or(0.0, |l| path_m_from_s(l.emission().support_s().0))
}

/// Light from a point light or laser arriving at `y` on a surface facing `normal`: the
/// irradiance (J m^-2), the distance and the light's emission delay (metres), or `None` when the
/// light is an area light, the point is outside a laser's beam, behind the surface or in shadow.
pub(super) fn point_light_at(
    scene: &Scene,
    light: &Light,
    y: Vec3,
    normal: Vec3,
) -> Option<(f64, f64, f64)> {
    let (position, intensity, emission) = match *light {
        Light::Point {
            position,
            intensity_j_per_sr,
            emission,
        } => (position, intensity_j_per_sr, emission),
        Light::Laser {
            position,
            direction,
            cos_divergence,
            intensity_j_per_sr,
            emission,
        } => {
            if (y - position).normalize().dot(direction) < cos_divergence {
                return None;
            }
            (position, intensity_j_per_sr, emission)
        }
        Light::Area { .. } => return None,
    };
    let to = position - y;
    let r = to.length();
    let cos = normal.dot(to) / r;
    if cos <= 0.0 {
        return None;
    }
    let origin = y + normal * surface_offset(y);
    if scene.occluded(
        &Ray::new(origin, (position - origin).normalize()),
        (position - origin).length() * (1.0 - 1e-9),
    ) {
        return None;
    }
    Some((
        intensity * cos / (r * r),
        r,
        path_m_from_s(emission.support_s().0),
    ))
}

/// Position of a point light or laser.
pub(super) fn light_position(light: &Light) -> Option<Vec3> {
    match *light {
        Light::Point { position, .. } | Light::Laser { position, .. } => Some(position),
        Light::Area { .. } => None,
    }
}

/// Whether the point `origin` (already lifted off its surface) sees the point `target` of a
/// surface facing `normal`, which is lifted the same way.
fn sees(scene: &Scene, origin: Vec3, target: Vec3, normal: Vec3) -> bool {
    let to = target + normal * surface_offset(target) - origin;
    !scene.occluded(
        &Ray::new(origin, to.normalize()),
        to.length() * (1.0 - 1e-9),
    )
}

/// Centre-to-centre visibility between two sides (virtual interfaces are transparent), through
/// the declared regions where they decide it (`walk`), else by a ray.
pub(super) fn visible(scene: &Scene, walk: &RegionWalk, a: &Side, b: &Side) -> bool {
    if let Some(answer) = regions::visible(scene, walk, a, b) {
        return answer;
    }
    let from = a.center + a.normal * surface_offset(a.center);
    let to = b.center + b.normal * surface_offset(b.center);
    let d = to - from;
    let len = d.length();
    !scene.occluded(&Ray::new(from, d / len), len * (1.0 - 1e-9))
}
