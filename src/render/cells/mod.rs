//! The seed's approximation procedure, deterministic: tessellate the interfaces into patches,
//! compute the first irradiance I_1 from the lights, then repeat R_k = S I_k (Lambertian
//! scattering, no delay) and I_{k+1} = P R_k (each patch's radiosity reaches every visible patch
//! through the exact point-to-polygon form factor, delayed by distance / c), summing what the eye
//! sees of each R_k. Stops when a certified bound on the energy still to come is below tolerance.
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

mod direct;
mod eye_samples;
mod form_factor;
mod gather;
mod kernel;
mod lattice;
mod leaves;
mod nearby;
mod patches;
mod regions;
mod second_bounce;

use super::{PhaseClock, RenderError, RenderSettings, RenderStats};
use crate::geometry::{Ray, Vec3, surface_offset};
use crate::scene::{Light, Scene};
use crate::tprf::Tprf;
use crate::units::path_m_from_s;
use eye_samples::eye_samples;
use form_factor::point_to_polygon;
use kernel::DelayKernel;
pub use patches::Graded;
use patches::{Side, check_supported, tessellate};
use rayon::prelude::*;
use second_bounce::second_bounce_from_point_lights;
use std::f64::consts::FRAC_1_PI;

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
/// Two sides whose radii add up to more than this fraction of their centres' distance are
/// dated by their energy-weighted distance (see `energy_weighted_distance`).
const NEAR_PAIR_RATIO: f64 = 0.25;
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

/// One receiver at the centre of each of `quarters` (the patch sides' quarters, four per side in
/// order), gathering irradiance for its quarter alone (weight 1; `pixel` is the quarter's index).
fn quarter_receivers(quarters: &[Side]) -> Vec<EyeSample> {
    quarters
        .iter()
        .enumerate()
        .filter(|(_, q)| q.albedo > 0.0)
        .map(|(i, q)| {
            let point = q.center;
            let (ha, hb) = (0.5 * q.edge_a, 0.5 * q.edge_b);
            EyeSample {
                pixel: i,
                weight: 1.0,
                point,
                side: i / 4,
                distance_m: 0.0,
                distance_change_a: 0.0,
                distance_change_b: 0.0,
                edge_points: [point - ha, point + ha, point - hb, point + hb],
                corner_points: [
                    point - ha - hb,
                    point + ha - hb,
                    point - ha + hb,
                    point + ha + hb,
                ],
                to_eye: false,
            }
        })
        .collect()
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

/// One sender seen by a receiver: form factor and delay kernel.
struct Link {
    sender: u32,
    form_factor: f64,
    /// The exact form factor from the sender's centre to this receiver: over all of a sender's
    /// links these tile what its centre sees, so their sum is the share of its flux that can
    /// land anywhere (1 in a closed room).
    sender_view: f64,
    /// Centre-to-centre distance, metres.
    delay_m: f64,
    kernel: DelayKernel,
}

/// Whether this method can solve `scene` (Lambertian, absorbing and virtual flat surfaces, impulse
/// emission), and if not, why.
pub fn supported(scene: &Scene) -> Result<(), RenderError> {
    check_supported(scene)
}

pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
) -> Result<(Tprf, RenderStats), RenderError> {
    check_supported(scene)?;
    let mut clock = PhaseClock::start();
    let reach = reach_of(scene);
    let tess = tessellate(scene, settings.cell_size_m, &reach);
    // Bounce 2 refines its senders where it needs to (see `second_bounce`), so it starts from
    // patches BOUNCE2_ROOT_FACTOR times larger: its cost then does not grow with the patch count.
    let bounce2_roots = tessellate(scene, BOUNCE2_ROOT_FACTOR * settings.cell_size_m, &reach);
    let sides = &tess.sides;
    let eye = &scene.eye;
    let axis = eye.axis;
    let w = axis.width_m;
    let mut stats = RenderStats::default();
    let lit_senders = second_bounce::LitSenders::new(
        scene,
        &bounce2_roots.sides,
        second_bounce::near_light_ratio(settings.eye_grid),
        &mut stats,
    );

    // The grid: eye bins extended back to the earliest emission, aligned with the eye's bins.
    // (Only impulses reach this solver, so the earliest emission is the smallest delay.)
    let earliest_m = scene.earliest_emission_m().min(0.0);
    let lead = (((axis.start_m - earliest_m) / w).ceil().max(0.0)) as usize;
    let origin_m = axis.start_m - lead as f64 * w;
    let grid_len = lead + axis.count;

    // The histograms: irradiance and radiosity per side, and the eye's layers, all on the grid,
    // which starts at the earliest emission (light can bounce for a while before the window).
    let histogram_bytes = (2 * sides.len() as u128
        + (settings.max_bounces as u128 + 2) * eye.layout.count() as u128)
        * grid_len as u128
        * 8;
    if histogram_bytes > settings.memory_limit_bytes as u128 {
        return Err(RenderError::TooLarge(format!(
            "the cells method would need {} for its histograms ({} patch sides x {} time bins from the first emission to the \
             window end), more than the limit of {}; use larger --cell-size or wider bins, or --method path",
            crate::units::format_bytes(histogram_bytes.min(u64::MAX as u128) as u64),
            sides.len(),
            grid_len,
            crate::units::format_bytes(settings.memory_limit_bytes)
        )));
    }
    clock.lap(&mut stats.phases, "tessellation");
    let samples = eye_samples(scene, &tess, settings.eye_grid, EYE_SPLITS, &mut stats);
    let layers = settings.max_bounces + 2;
    let pixels = eye.layout.count();
    let mut tprf = Tprf::zeros(
        axis,
        eye.layout,
        eye.response.quantity(),
        settings.max_bounces,
    );
    tprf.samples_per_pixel = (settings.eye_grid * settings.eye_grid) as u64;
    // Eye histograms per layer on the grid, folded onto the eye's bins at the end.
    let mut eye_grid_layers = vec![vec![0.0; pixels * grid_len]; layers];
    let layer_of = |k: usize| k.min(settings.max_bounces + 1);

    // Bounce 0 (emitters seen directly) and bounce 1 (direct light at the visible point), exact
    // at each eye sample rather than averaged over its patch.
    {
        let (layer0, rest) = eye_grid_layers.split_at_mut(1);
        direct::eye_direct(
            scene,
            &tess,
            &samples,
            settings.eye_grid,
            (origin_m, w, grid_len),
            &mut layer0[0],
            &mut rest[layer_of(1) - 1],
            &mut stats,
        );
    }

    // I_1 on every patch side from the lights.
    let mut irradiance: Vec<f64> = vec![0.0; sides.len() * grid_len];
    irradiance
        .par_chunks_mut(grid_len)
        .enumerate()
        .for_each(|(j, out)| {
            let side = &sides[j];
            if side.albedo > 0.0 {
                direct::direct_on_side(scene, sides, side, origin_m, w, out);
            }
        });

    clock.lap(&mut stats.phases, "direct light");
    let mut links = build_links(
        scene,
        sides,
        sides,
        |j, i| i / 2 == j / 2,
        grid_len,
        w,
        &mut stats,
    );
    clock.lap(&mut stats.phases, "links");
    let rho_max = sides.iter().map(|s| s.albedo).fold(0.0, f64::max);
    // Flux reaching all receivers per unit flux leaving sender i. The reciprocal form factors
    // of the links do not add up to the share of a sender's hemisphere that other patches fill
    // (in a closed box about 0.5% short per bounce, which compounds over a stiff Neumann series),
    // while the factors seen from the sender's centre do by construction: scale each sender's
    // links to that share, and never above 1 (no patch passes on more than it emits), which
    // also makes the transfer contract.
    let outflow_of = |links: &[Vec<Link>]| {
        let mut outflow = vec![0.0; sides.len()];
        let mut view = vec![0.0; sides.len()];
        for (j, list) in links.iter().enumerate() {
            for l in list {
                outflow[l.sender as usize] += sides[j].area * l.form_factor;
                view[l.sender as usize] += l.sender_view;
            }
        }
        (outflow, view)
    };
    let (outflow, view) = outflow_of(&links);
    let scale: Vec<f64> = outflow
        .iter()
        .zip(&view)
        .zip(sides)
        .map(|((o, v), s)| {
            let current = o / s.area;
            if current > 0.0 {
                v.min(1.0) / current
            } else {
                1.0
            }
        })
        .collect();
    links.par_iter_mut().for_each(|list| {
        list.iter_mut()
            .for_each(|l| l.form_factor *= scale[l.sender as usize])
    });
    let (outflow, _) = outflow_of(&links);
    let spread_max = outflow
        .iter()
        .zip(sides)
        .map(|(o, s)| o / s.area)
        .fold(0.0, f64::max);
    let contraction = rho_max * spread_max;
    // Eye value per unit flux leaving a side, at most: bounds what later bounces can add.
    let mut seen = vec![0.0; sides.len()];
    for s in &samples {
        seen[s.side] += s.weight;
    }
    let eye_per_flux = seen
        .iter()
        .zip(sides)
        .map(|(v, s)| v * FRAC_1_PI / s.area)
        .fold(0.0, f64::max);
    let shortest_to_eye: Vec<f64> = sides
        .iter()
        .map(|s| ((s.center - eye.position).length() - s.radius()).max(0.0))
        .collect();

    let area_lit = scene.lights.iter().any(|l| matches!(l, Light::Area { .. }));
    // Gather samples for bounces 3 and up: a quarter of the eye grid per side (see
    // GATHER_GRID_MIN), refined near other surfaces. Their kernels are summed per pixel and kept
    // for every iteration (a stiff scene's hundred bounces do not each pay for the refinement)
    // when a bound on their size fits in an eighth of the memory limit; otherwise each eye
    // sample reads the radiosity of the patch it lands on.
    let gather_samples = eye_samples(
        scene,
        &tess,
        gather_grid(settings.eye_grid),
        GATHER_SPLITS,
        &mut stats,
    );
    // The patches' quarters: I_2 is gathered at their centres for point lights (whatever else
    // fits), and bounces 3 and 4 are gathered from their own R_2 and R_3 where that fits.
    let quarters: Vec<Side> = if area_lit {
        Vec::new()
    } else {
        sides.iter().flat_map(|s| s.quarters()).collect()
    };
    let fits = |senders: &[Side]| gather_fits(senders, &gather_samples, w, settings);
    let gather_points = fits(sides)
        .then(|| gather::gather_points(scene, sides, sides, &gather_samples, grid_len, w));
    let quarter_points = (!quarters.is_empty() && gather_points.is_some() && fits(&quarters))
        .then(|| gather::gather_points(scene, sides, &quarters, &gather_samples, grid_len, w));
    clock.lap(&mut stats.phases, "gather kernels");
    let mut quarter_radiosity: Option<Vec<f64>> = None;
    let mut quarter_links: Option<Vec<Vec<Link>>> = None;
    let mut radiosity = vec![0.0; sides.len() * grid_len];
    let mut bound;
    let iterations;
    let mut window_exhausted = false;
    let mut bound_estimated = false;
    let mut previous_live_flux = 0.0f64;
    let mut k = 1;
    loop {
        // R_k = S I_k: Lambertian scattering, no delay.
        radiosity
            .par_chunks_mut(grid_len)
            .zip(irradiance.par_chunks(grid_len))
            .enumerate()
            .for_each(|(j, (r, e))| {
                let albedo = sides[j].albedo;
                r.iter_mut().zip(e).for_each(|(r, e)| *r = albedo * e);
            });
        // What the eye sees of R_k. Bounce 1 was done exactly above and bounce 2 is gathered at
        // each eye sample's own point straight from the lights; bounce k + 1 is gathered from
        // the patches' R_k at the gather samples (or, where those would not fit in memory, read
        // off the radiosity of the patch each eye sample lands on).
        if k == 1 && !area_lit {
            let layer = &mut eye_grid_layers[layer_of(2)];
            second_bounce_from_point_lights(
                scene,
                sides,
                &lit_senders,
                &samples,
                origin_m,
                grid_len,
                w,
                layer,
                &mut stats,
            );
            clock.lap(&mut stats.phases, "bounce 2 at the eye");
        }
        if let (Some(mut r), Some(points)) = (quarter_radiosity.take(), &quarter_points) {
            // Bounces 3 and 4 from the quarters' own R_2 and R_3.
            r.par_chunks_mut(grid_len).enumerate().for_each(|(i, h)| {
                let albedo = quarters[i].albedo;
                h.iter_mut().for_each(|x| *x *= albedo);
            });
            let active: Vec<std::ops::Range<usize>> =
                r.par_chunks(grid_len).map(active_range).collect();
            gather::gather(
                points,
                &r,
                &active,
                grid_len,
                &mut eye_grid_layers[layer_of(k + 1)],
            );
        } else if let Some(points) = &gather_points {
            if k >= 2 || area_lit {
                let active: Vec<std::ops::Range<usize>> =
                    radiosity.par_chunks(grid_len).map(active_range).collect();
                let layer = &mut eye_grid_layers[layer_of(k + 1)];
                gather::gather(points, &radiosity, &active, grid_len, layer);
            }
        } else if k >= 3 || (k == 2 && area_lit) {
            let layer = &mut eye_grid_layers[layer_of(k)];
            for s in &samples {
                let r = &radiosity[s.side * grid_len..(s.side + 1) * grid_len];
                let spread = s.distance_change_a.hypot(s.distance_change_b);
                let kernel = DelayKernel::new(s.distance_m, spread, w, grid_len);
                kernel.apply(
                    r,
                    active_range(r),
                    s.weight * FRAC_1_PI,
                    &mut layer[s.pixel * grid_len..(s.pixel + 1) * grid_len],
                );
            }
        }
        clock.lap(&mut stats.phases, "gathers");
        // Flux of R_k that can still reach the eye before the window ends.
        let live_flux: f64 = (0..sides.len())
            .into_par_iter()
            .map(|j| {
                let last = ((axis.end_m() - shortest_to_eye[j] - origin_m) / w)
                    .ceil()
                    .clamp(0.0, grid_len as f64) as usize;
                sides[j].area
                    * radiosity[j * grid_len..j * grid_len + last]
                        .iter()
                        .sum::<f64>()
            })
            .sum();
        let seen_so_far: f64 = eye_grid_layers.iter().flatten().sum();
        bound = if contraction < 1.0 {
            eye_per_flux * live_flux * contraction / (1.0 - contraction)
        } else {
            f64::INFINITY
        };
        // Where the discrete transfer does not provably contract (coarse patches can make its
        // column sums exceed 1), estimate the rest from the observed decay of the live flux
        // instead; the result then says its bound is an estimate.
        let decay = if previous_live_flux > 0.0 {
            live_flux / previous_live_flux
        } else {
            1.0
        };
        previous_live_flux = live_flux;
        let estimate = if decay < 1.0 {
            eye_per_flux * live_flux * decay / (1.0 - decay)
        } else {
            f64::INFINITY
        };
        if !bound.is_finite() && k >= 3 && estimate <= settings.tolerance * seen_so_far {
            bound = estimate;
            bound_estimated = true;
        }
        if live_flux == 0.0 || bound <= settings.tolerance * seen_so_far || k >= MAX_ITERATIONS {
            if live_flux == 0.0 {
                bound = 0.0;
                window_exhausted = true;
            }
            iterations = k;
            break;
        }
        // I_{k+1} = P R_k, over the bins that hold radiosity and whose light can still reach the
        // eye inside the window after the transfer (later bins are left out: they cannot).
        if k == 1 && !area_lit {
            // I_2 from the lights through one bounce, gathered at points of each patch the way
            // the eye samples gather bounce 2: the patch-to-patch links would give the patch
            // beside a corner the timing and irradiance of its centre.
            // Each quarter keeps its own I_2, so the gather of bounce 3 can read R_2 at half the
            // patch size (the radiosity peaks beside a corner and under the light, and a patch's
            // mean misses a peak by the square of its size); the patch gets their mean.
            let receivers = quarter_receivers(&quarters);
            let mut quarter_irradiance = vec![0.0; quarters.len() * grid_len];
            second_bounce_from_point_lights(
                scene,
                sides,
                &lit_senders,
                &receivers,
                origin_m,
                grid_len,
                w,
                &mut quarter_irradiance,
                &mut stats,
            );
            mean_of_quarters(&quarter_irradiance, grid_len, &mut irradiance);
            quarter_radiosity = Some(quarter_irradiance);
            clock.lap(&mut stats.phases, "bounce 2 on patches");
            k += 1;
            continue;
        }
        let active: Vec<std::ops::Range<usize>> =
            radiosity.par_chunks(grid_len).map(active_range).collect();
        if (2..QUARTER_BOUNCES).contains(&k)
            && quarter_points.is_some()
            && quarters.len() * sides.len() <= QUARTER_LINK_PAIRS_MAX
        {
            // I_{k+1} on each quarter, so the next bounce too is gathered from radiosity at
            // half the patch size (see QUARTER_BOUNCES); the quarter links are built once.
            let quarter_links = quarter_links.get_or_insert_with(|| {
                quarter_links_scaled(scene, &quarters, sides, &links, grid_len, w, &mut stats)
            });
            let mut quarter_irradiance = vec![0.0; quarters.len() * grid_len];
            let window = Window {
                end_m: axis.end_m() - origin_m,
                w,
                grid_len,
            };
            window.transfer(
                quarter_links,
                (&radiosity, &active),
                |q| shortest_to_eye[q / 4],
                &mut quarter_irradiance,
            );
            mean_of_quarters(&quarter_irradiance, grid_len, &mut irradiance);
            quarter_radiosity = Some(quarter_irradiance);
            clock.lap(&mut stats.phases, "transfers");
            k += 1;
            continue;
        }
        let window = Window {
            end_m: axis.end_m() - origin_m,
            w,
            grid_len,
        };
        window.transfer(
            &links,
            (&radiosity, &active),
            |j| shortest_to_eye[j],
            &mut irradiance,
        );
        clock.lap(&mut stats.phases, "transfers");
        k += 1;
    }

    // Fold the grid onto the eye's bins.
    for (layer, grid) in eye_grid_layers.iter().enumerate() {
        for p in 0..pixels {
            let src = &grid[p * grid_len + lead..(p + 1) * grid_len];
            tprf.layers[layer][p * axis.count..(p + 1) * axis.count].copy_from_slice(src);
        }
    }
    for i in 0..tprf.total.len() {
        tprf.total[i] = tprf.layers.iter().map(|l| l[i]).sum();
    }
    tprf.left_out.energy_bound = bound.is_finite().then_some(bound);
    tprf.left_out.note = if bound_estimated {
        format!(
            "deterministic: {} patch sides of at most {} m ({} patches culled), {} bounces computed; the transfer does not provably \
             contract here (factor {:.4} >= 1), so the {:.3e} left out is an estimate from the observed decay of the flux, not a bound",
            sides.len(),
            settings.cell_size_m,
            tess.culled_patches,
            iterations,
            contraction,
            bound
        )
    } else if window_exhausted {
        format!(
            "deterministic: {} patch sides of at most {} m ({} patches culled: no light path through them arrives in the window), {} bounces computed, until no radiosity was left that could reach the eye before the window ends: nothing inside the window was left out; tessellation error is not bounded, compare a finer --cell-size",
            sides.len(),
            settings.cell_size_m,
            tess.culled_patches,
            iterations
        )
    } else if bound.is_finite() {
        format!(
            "deterministic: {} patch sides of at most {} m ({} patches culled: no light path through them arrives in the window), {} bounces computed; the bounces not computed add at most {:.3e} \
             (certified for the tessellated scene: contraction {:.4}); tessellation error is not bounded, compare a finer --cell-size",
            sides.len(),
            settings.cell_size_m,
            tess.culled_patches,
            iterations,
            bound,
            contraction
        )
    } else {
        format!(
            "deterministic: {} bounces computed; no bound on the rest, since the transfer does not contract (factor {:.4} >= 1)",
            iterations, contraction
        )
    };
    Ok((tprf, stats))
}

/// Gather samples per pixel edge: a quarter of the eye grid, at least GATHER_GRID_MIN (or the
/// eye grid where that is smaller).
fn gather_grid(eye_grid: usize) -> usize {
    (eye_grid / 4).max(eye_grid.min(GATHER_GRID_MIN))
}

/// Whether the gather kernels from `senders` to `samples` are kept: a bound on their size fits
/// in an eighth of the memory limit.
fn gather_fits(senders: &[Side], samples: &[EyeSample], w: f64, settings: &RenderSettings) -> bool {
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
    /// Directions per pixel edge for bounces 0 and 1.
    pub direct_grid: usize,
    /// Whether the gather kernels from the patches, and from their quarters, fit.
    pub gather_kept: bool,
    pub quarter_gather_kept: bool,
    /// Whether bounce 2 and I_2 come straight from point lights (no area light).
    pub point_light_bounce2: bool,
}

pub fn plan(scene: &Scene, settings: &RenderSettings) -> Result<CellsPlan, RenderError> {
    check_supported(scene)?;
    if settings.cell_size_m <= 0.0 || settings.eye_grid == 0 {
        return Err(RenderError::BadCells);
    }
    let tess = tessellate(scene, settings.cell_size_m, &reach_of(scene));
    let mut stats = RenderStats::default();
    let w = scene.eye.axis.width_m;
    let pixels = scene.eye.layout.count();
    let samples = eye_samples(scene, &tess, settings.eye_grid, EYE_SPLITS, &mut stats);
    let g = gather_grid(settings.eye_grid);
    let gather_samples = eye_samples(scene, &tess, g, GATHER_SPLITS, &mut stats);
    let area_lit = scene.lights.iter().any(|l| matches!(l, Light::Area { .. }));
    let gather_kept = gather_fits(&tess.sides, &gather_samples, w, settings);
    let quarter_gather_kept = !area_lit && gather_kept && {
        let quarters: Vec<Side> = tess.sides.iter().flat_map(|s| s.quarters()).collect();
        gather_fits(&quarters, &gather_samples, w, settings)
    };
    Ok(CellsPlan {
        sides: tess.sides.len(),
        culled_patches: tess.culled_patches,
        graded: tess.graded.clone(),
        eye_samples: samples.len(),
        eye_samples_plain: pixels * settings.eye_grid.pow(2),
        gather_samples: gather_samples.len(),
        gather_samples_plain: pixels * g * g,
        direct_grid: settings.eye_grid * direct::direct_refinement(scene, &tess, settings.eye_grid),
        gather_kept,
        quarter_gather_kept,
        point_light_bounce2: !area_lit,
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

/// The time grid as transfers see it: where the window ends (metres of path from the grid's
/// origin), the bin width and the bin count.
struct Window {
    end_m: f64,
    w: f64,
    grid_len: usize,
}

impl Window {
    /// I = P R through `links` (per receiver) into `out` (per receiver, overwritten), over the
    /// bins of each sender that hold radiosity (`radiosity.1`) and whose light can still reach
    /// the eye inside the window after the transfer, given each receiver's shortest way to it.
    fn transfer(
        &self,
        links: &[Vec<Link>],
        radiosity: (&[f64], &[std::ops::Range<usize>]),
        shortest_to_eye: impl Fn(usize) -> f64 + Sync,
        out: &mut [f64],
    ) {
        let (grid_len, w) = (self.grid_len, self.w);
        out.par_chunks_mut(grid_len).enumerate().for_each(|(j, e)| {
            e.fill(0.0);
            let reach_m = self.end_m - shortest_to_eye(j);
            for link in &links[j] {
                let i = link.sender as usize;
                let source = &radiosity.0[i * grid_len..(i + 1) * grid_len];
                let useful = (((reach_m - link.delay_m) / w).ceil() + 2.0)
                    .clamp(0.0, grid_len as f64) as usize;
                let range = radiosity.1[i].start..radiosity.1[i].end.min(useful);
                link.kernel.apply(source, range, link.form_factor, e);
            }
        });
    }
}

/// Links from every sender side to every quarter receiver, each sender's scaled to carry the same
/// flux as its (already scaled) patch links.
fn quarter_links_scaled(
    scene: &Scene,
    quarters: &[Side],
    sides: &[Side],
    links: &[Vec<Link>],
    grid_len: usize,
    w: f64,
    stats: &mut RenderStats,
) -> Vec<Vec<Link>> {
    let mut quarter_links = build_links(
        scene,
        quarters,
        sides,
        |q, i| i / 2 == (q / 4) / 2,
        grid_len,
        w,
        stats,
    );
    let mut patch_flux = vec![0.0; sides.len()];
    for (j, list) in links.iter().enumerate() {
        for l in list {
            patch_flux[l.sender as usize] += sides[j].area * l.form_factor;
        }
    }
    let mut quarter_flux = vec![0.0; sides.len()];
    for (q, list) in quarter_links.iter().enumerate() {
        for l in list {
            quarter_flux[l.sender as usize] += quarters[q].area * l.form_factor;
        }
    }
    quarter_links.par_iter_mut().for_each(|list| {
        for l in list.iter_mut() {
            let i = l.sender as usize;
            if quarter_flux[i] > 0.0 {
                l.form_factor *= patch_flux[i] / quarter_flux[i];
            }
        }
    });
    quarter_links
}

/// Each side's histogram in `sides` set to the mean of its four quarters' in `quarters` (the
/// quarters have equal areas).
fn mean_of_quarters(quarters: &[f64], grid_len: usize, sides: &mut [f64]) {
    sides
        .par_chunks_mut(grid_len)
        .zip(quarters.par_chunks(4 * grid_len))
        .for_each(|(e, four)| {
            e.fill(0.0);
            for part in four.chunks(grid_len) {
                e.iter_mut().zip(part).for_each(|(e, p)| *e += 0.25 * p);
            }
        });
}

/// Bins of `h` that hold anything: transfers skip the empty head and tail.
fn active_range(h: &[f64]) -> std::ops::Range<usize> {
    let first = h.iter().position(|&x| x != 0.0).unwrap_or(h.len());
    let last = h.iter().rposition(|&x| x != 0.0).map_or(first, |i| i + 1);
    first..last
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

/// Centre-to-centre visibility between two sides (virtual interfaces are transparent).
pub(super) fn visible(scene: &Scene, a: &Side, b: &Side) -> bool {
    if let Some(answer) = regions::visible(scene, a, b) {
        return answer;
    }
    let from = a.center + a.normal * surface_offset(a.center);
    let to = b.center + b.normal * surface_offset(b.center);
    let d = to - from;
    let len = d.length();
    !scene.occluded(&Ray::new(from, d / len), len * (1.0 - 1e-9))
}

/// The distance between two sides averaged with the weights light passes between them (the
/// point-to-point kernel cos cos / r^2 over pairs of their quarters' centres), or `None` where no
/// pair faces each other. The centres' distance dates the transfer late: between patches that
/// meet at a corner the kernel is largest, and the paths shortest, along the shared edge.
fn energy_weighted_distance(a: &Side, b: &Side) -> Option<f64> {
    let qb = leaves::Leaf::of_side(b).quarter_centres();
    let (weight, weighted) = leaves::Leaf::of_side(a)
        .quarter_centres()
        .iter()
        .map(|&x| form_factor::weighted_distance_sums(x, a.normal, &qb, b.normal))
        .fold((0.0, 0.0), |(w, d), (wx, dx)| (w + wx, d + dx));
    (weight > 0.0).then(|| weighted / weight)
}

/// For every receiving side, the sides it sees with their form factors and delay kernels.
/// `same_patch(j, i)`: whether receiver j and sender i are (parts of) one patch, which cannot
/// send to itself.
fn build_links(
    scene: &Scene,
    receivers: &[Side],
    senders: &[Side],
    same_patch: impl Fn(usize, usize) -> bool + Sync,
    grid_len: usize,
    w: f64,
    stats: &mut RenderStats,
) -> Vec<Vec<Link>> {
    let rays = std::sync::atomic::AtomicU64::new(0);
    let links: Vec<Vec<Link>> = (0..receivers.len())
        .into_par_iter()
        .map(|j| {
            let rj = &receivers[j];
            let mut list = Vec::new();
            if rj.albedo <= 0.0 {
                return list;
            }
            for (i, si) in senders.iter().enumerate() {
                // Senders with radiosity to give, other patches only, facing each other.
                if si.albedo <= 0.0 || same_patch(j, i) {
                    continue;
                }
                let d = si.center - rj.center;
                if si.normal.dot(-d) <= 0.0 || rj.normal.dot(d) <= 0.0 {
                    continue;
                }
                // Reciprocal by construction: average the flux estimate made at j's centre with
                // the one made at i's centre (A_j F(j <- i) = A_i F(i <- j) for exact factors);
                // this halves the excess of centre-point factors between touching patches.
                let at_j = point_to_polygon(rj.center, rj.normal, si.polygon());
                let at_i = point_to_polygon(si.center, si.normal, rj.polygon());
                let form_factor = 0.5 * (at_j + at_i * si.area / rj.area);
                if form_factor <= 0.0 {
                    continue;
                }
                rays.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if !visible(scene, rj, si) {
                    continue;
                }
                let dist = d.length();
                let r_hat = d / dist;
                // Far apart, the centres' distance is right to second order in size / distance.
                let near = si.radius() + rj.radius() > NEAR_PAIR_RATIO * dist;
                let delay_m = if near {
                    energy_weighted_distance(rj, si).unwrap_or(dist)
                } else {
                    dist
                };
                let spread = (r_hat.dot(si.edge_a).powi(2)
                    + r_hat.dot(si.edge_b).powi(2)
                    + r_hat.dot(rj.edge_a).powi(2)
                    + r_hat.dot(rj.edge_b).powi(2))
                .sqrt();
                // Keep the spread inside the delays the pair can have: never shorter than the
                // closest the two patches come (adjacent patches at a corner: zero).
                let closest = (dist - si.radius() - rj.radius()).max(0.0);
                let spread = spread.min(2.0 * (delay_m - closest));
                list.push(Link {
                    sender: i as u32,
                    form_factor,
                    sender_view: at_i,
                    delay_m,
                    kernel: DelayKernel::new(delay_m, spread, w, grid_len),
                });
            }
            list
        })
        .collect();
    stats.shadow_rays += rays.into_inner();
    links
}
