//! Light straight from the lights: bounces 0 and 1 as the eye sees them, at a grid of eye
//! samples finer than the solver's (one shadow ray each, and most of the energy), and the first
//! irradiance I_1 averaged over each patch side.

use super::emitter_cover::LightRect;
use super::eye_samples::grid_rows;
use super::form_factor::point_to_polygon;
use super::grid::Grid;
use super::kernel::DelayKernel;
use super::patches::{Side, Tessellation};
use super::regions::RegionWalk;
use super::{EyeSample, area_light_delay_m, light_position, point_light_at, visible};
use crate::geometry::{Ray, Vec3, surface_offset};
use crate::render::RenderStats;
use crate::scene::{Light, Scene};
use rayon::prelude::*;
use std::f64::consts::{FRAC_1_PI, PI};

/// Points per patch edge used to integrate the direct light over a patch.
const DIRECT_SUBSAMPLES: usize = 4;
/// How much finer than `--eye-grid` the grid for bounces 0 and 1 may get, at most ...
const DIRECT_REFINE: usize = 8;
/// ... while that cap stays within this many shadow rays (eye samples over all pixels times
/// the point lights and emitting patch sides each one tests); each pixel stops refining below
/// the cap once the error estimate of its last grids is within the tolerance.
const DIRECT_WORK_MAX: usize = 1 << 22;
/// Rows of the refined grid per work item: its samples are traced, used and dropped together.
const ROWS_PER_ITEM: usize = 8;
/// Work items whose histograms are held at once.
const ITEMS_PER_BATCH: usize = 64;
/// Pixels refined together (each holds two levels' histograms until it is settled).
const PIXELS_PER_BATCH: usize = 64;

/// Bounce 0 into `layer0` and bounce 1 into `layer1` (per pixel, `grid.len` bins each). Where
/// the budget allows (see `direct_refinement`), each pixel's grid of directions is refined by
/// doubling from an eighth of `eye_grid` until an error estimate of the last grid (from the
/// changes between successive grids, relative L1 over the pixel's bins inside the window; see
/// `Refining::step`) is within `tolerance`, `eye_grid` at least, or up to `eye_grid` times the
/// refinement cap; otherwise the eye samples `samples` (split near other surfaces) serve as
/// they are.
#[allow(clippy::too_many_arguments)]
pub fn eye_direct(
    scene: &Scene,
    tess: &Tessellation,
    samples: &[EyeSample],
    eye_grid: usize,
    grid: &Grid,
    tolerance: f64,
    layer0: &mut [f64],
    layer1: &mut [f64],
    stats: &mut RenderStats,
) {
    let pixels = scene.eye.layout.count();
    // The emitting sides, looked up once: each sample tests every one of them.
    let emitters: Vec<&Side> = tess
        .sides
        .iter()
        .filter(|s| s.emitted_radiance > 0.0)
        .collect();
    let trace = Tracer {
        scene,
        tess,
        emitters: &emitters,
        grid: grid.triple(),
    };
    let refine = direct_refinement(scene, tess, eye_grid);
    let grid_len = grid.len;
    let mut add = |pixel: usize, h0: &[f64], h1: &[f64]| {
        let span = pixel * grid_len..(pixel + 1) * grid_len;
        layer0[span.clone()]
            .iter_mut()
            .zip(h0)
            .for_each(|(t, v)| *t += v);
        layer1[span].iter_mut().zip(h1).for_each(|(t, v)| *t += v);
    };
    if refine == 1 {
        // Work items: each pixel's samples (they come in pixel order).
        let mut by_pixel = Vec::new();
        let mut start = 0;
        while start < samples.len() {
            let p = samples[start].pixel;
            let end = start + samples[start..].iter().take_while(|s| s.pixel == p).count();
            by_pixel.push((p, Work::Samples(&samples[start..end])));
            start = end;
        }
        for batch in by_pixel.chunks(ITEMS_PER_BATCH) {
            for (pixel, h0, h1, local) in trace.items(batch) {
                add(pixel, &h0, &h1);
                stats.add(&local);
            }
        }
        return;
    }
    let levels = grid_levels(eye_grid, refine);
    let window = grid.lead..grid_len;
    let all: Vec<usize> = (0..pixels).collect();
    for batch in all.chunks(PIXELS_PER_BATCH) {
        let mut refining: Vec<Refining> = (0..batch.len()).map(|_| Refining::default()).collect();
        for (li, &n) in levels.iter().enumerate() {
            let open: Vec<usize> = (0..batch.len())
                .filter(|&i| refining[i].kept.is_none())
                .collect();
            if open.is_empty() {
                break;
            }
            let items: Vec<(usize, Work)> = open
                .iter()
                .flat_map(|&i| {
                    (0..n)
                        .step_by(ROWS_PER_ITEM)
                        .map(move |r| (batch[i], Work::Rows(n, r..(r + ROWS_PER_ITEM).min(n))))
                })
                .collect();
            let mut level: Vec<Layers> =
                vec![[vec![0.0; grid_len], vec![0.0; grid_len]]; batch.len()];
            for chunk in items.chunks(ITEMS_PER_BATCH) {
                for (pixel, h0, h1, local) in trace.items(chunk) {
                    let [l0, l1] = &mut level[pixel - batch[0]];
                    l0.iter_mut().zip(&h0).for_each(|(t, v)| *t += v);
                    l1.iter_mut().zip(&h1).for_each(|(t, v)| *t += v);
                    stats.add(&local);
                }
            }
            let final_level = li + 1 == levels.len();
            for &i in &open {
                let this = std::mem::take(&mut level[i]);
                refining[i].step(this, n, n >= eye_grid, final_level, tolerance, &window);
            }
        }
        for (i, state) in refining.into_iter().enumerate() {
            if let Some([h0, h1]) = state.kept {
                add(batch[i], &h0, &h1);
            }
        }
    }
}

/// Bounces 0 and 1 of one pixel on one grid of directions.
type Layers = [Vec<f64>; 2];

/// One pixel's refinement: the plain histograms of its last grid, their extrapolation, the
/// changes between successive grids, and what it keeps once settled.
#[derive(Default)]
struct Refining {
    /// The last grid's cells per pixel edge, and its plain histograms.
    n: usize,
    plain: Option<Layers>,
    extrapolated: Option<Layers>,
    /// Relative L1 change of the plain histograms between the last two grids ...
    plain_change: Option<f64>,
    /// ... and of the extrapolated ones.
    extrapolated_change: Option<f64>,
    kept: Option<Layers>,
}

impl Refining {
    /// Take the histograms `this` of the next grid, `n` cells per pixel edge. Where the grids
    /// may settle (`may_settle`: `eye_grid` reached), the extrapolated histograms are kept if
    /// their error estimate is within `tolerance` and no bin is negative, else the plain ones if
    /// theirs is; on the last grid the plain ones are kept regardless (the fixed budget).
    fn step(
        &mut self,
        this: Layers,
        n: usize,
        may_settle: bool,
        final_level: bool,
        tolerance: f64,
        window: &std::ops::Range<usize>,
    ) {
        let coarse_n = std::mem::replace(&mut self.n, n);
        let Some(before) = self.plain.take() else {
            self.plain = Some(this);
            return;
        };
        let plain_change = relative_change(&this, &before, window);
        // The plain rule's error falls with the square of the cell (midpoint rule over each
        // cell, the path length linear across it): cancelling that term leaves a higher order.
        let r2 = (n as f64 / coarse_n as f64).powi(2);
        let extrapolated: Layers = [0, 1].map(|l| {
            this[l]
                .iter()
                .zip(&before[l])
                .map(|(fine, coarse)| (r2 * fine - coarse) / (r2 - 1.0))
                .collect()
        });
        let extrapolated_change = self
            .extrapolated
            .as_ref()
            .map(|e| relative_change(&extrapolated, e, window));
        let plain_ok = error_estimate(plain_change, self.plain_change) <= tolerance;
        let extrapolated_ok = extrapolated_change
            .is_some_and(|c| extrapolated_error_estimate(c, self.extrapolated_change) <= tolerance)
            && extrapolated
                .iter()
                .all(|h| h[window.clone()].iter().all(|&v| v >= 0.0));
        if may_settle && extrapolated_ok {
            self.kept = Some(extrapolated);
            return;
        }
        if (may_settle && plain_ok) || final_level {
            self.kept = Some(this);
            return;
        }
        self.plain = Some(this);
        self.extrapolated = Some(extrapolated);
        self.plain_change = Some(plain_change);
        self.extrapolated_change = extrapolated_change;
    }
}

/// The L1 difference of `this` and `before` over both layers' bins in `window`, relative to
/// the mass of `this` there.
fn relative_change(this: &Layers, before: &Layers, window: &std::ops::Range<usize>) -> f64 {
    let mut change = 0.0;
    let mut mass = 0.0;
    for l in 0..2 {
        for b in window.clone() {
            change += (this[l][b] - before[l][b]).abs();
            mass += this[l][b];
        }
    }
    if change == 0.0 { 0.0 } else { change / mass }
}

/// The error of the plain histograms of the finer of two grids whose histograms differ by
/// `change` (relative L1), given the change between the two before (`before`): where halving the
/// cell has cut the change at least 3 times (second order gives 4: on the TMF8820 plane 3.9-4.7),
/// the rest of the series of changes is geometric and sums to change / (ratio - 1), the ratio
/// taken at most 4; otherwise the change itself.
fn error_estimate(change: f64, before: Option<f64>) -> f64 {
    match before {
        Some(before) if change > 0.0 && before >= 3.0 * change => {
            change / ((before / change).min(4.0) - 1.0)
        }
        _ => change,
    }
}

/// The error of the extrapolated histograms of the finer of two grids, from the change of the
/// extrapolation between them (`change`) and the one before (`before`). With the square term
/// cancelled the next is of third order (ratio 8 per halving; on the TMF8820 plane's zones
/// 5.6-8.3 where the sequence is regular): a ratio of 3 to 16 is taken as convergence, at most
/// 8, and the rest summed as a geometric series. A ratio above 16 is more than the order
/// explains, a sign change of the error rather than its end: the change before, over 8 - 1,
/// stands in for it (on the plane's centre zone the change fell 38 times from grid 32 to 64
/// while the error fell 1.2 times). Below 3, the change itself.
fn extrapolated_error_estimate(change: f64, before: Option<f64>) -> f64 {
    const ORDER_RATIO: f64 = 8.0;
    match before {
        Some(before) if before > 16.0 * change => before / (ORDER_RATIO - 1.0),
        Some(before) if before >= 3.0 * change => {
            change / ((before / change).min(ORDER_RATIO) - 1.0)
        }
        _ => change,
    }
}

/// The grids per pixel edge the refinement tries: an eighth, a quarter and half of `eye_grid`
/// (to compare `eye_grid` with), `eye_grid`, then doubling, and last `eye_grid * refine` (the cap).
fn grid_levels(eye_grid: usize, refine: usize) -> Vec<usize> {
    let mut levels = Vec::new();
    // Three grids below `eye_grid` where it has them: the extrapolation's error estimate needs
    // two changes of it, hence four grids, by the time `eye_grid` is reached.
    for coarser in [8, 4, 2] {
        if eye_grid >= coarser && eye_grid % coarser == 0 {
            levels.push(eye_grid / coarser);
        }
    }
    let mut n = eye_grid;
    while n < eye_grid * refine {
        levels.push(n);
        n *= 2;
    }
    levels.push(eye_grid * refine);
    levels
}

/// What one work item traces: rows of a pixel's `n x n` grid, or eye samples already traced.
enum Work<'a> {
    Rows(usize, std::ops::Range<usize>),
    Samples(&'a [EyeSample]),
}

/// What the direct light of a work item needs.
struct Tracer<'a> {
    scene: &'a Scene,
    tess: &'a Tessellation,
    emitters: &'a [&'a Side],
    grid: (f64, f64, usize),
}

impl Tracer<'_> {
    /// Bounces 0 and 1 of each work item (its pixel, histograms and counts), in parallel, in
    /// the items' order.
    fn items(&self, items: &[(usize, Work)]) -> Vec<(usize, Vec<f64>, Vec<f64>, RenderStats)> {
        let grid_len = self.grid.2;
        items
            .par_iter()
            .map(|(pixel, work)| {
                let mut local = RenderStats::default();
                let traced;
                let these = match work {
                    Work::Rows(n, rows) => {
                        traced =
                            grid_rows(self.scene, self.tess, *n, *pixel, rows.clone(), &mut local);
                        &traced[..]
                    }
                    Work::Samples(samples) => samples,
                };
                let (mut h0, mut h1) = (vec![0.0; grid_len], vec![0.0; grid_len]);
                for s in these {
                    direct_at_sample(
                        self.scene,
                        self.tess,
                        self.emitters,
                        s,
                        self.grid,
                        (&mut h0, &mut h1),
                        &mut local,
                    );
                }
                (*pixel, h0, h1, local)
            })
            .collect()
    }
}

/// How many times finer than `eye_grid` the grid of bounces 0 and 1 is: up to DIRECT_REFINE,
/// while each sample's shadow rays (one per point light and per emitting side) stay within
/// DIRECT_WORK_MAX over all pixels.
pub fn direct_refinement(scene: &Scene, tess: &Tessellation, eye_grid: usize) -> usize {
    let pixels = scene.eye.layout.count();
    let point_lights = scene
        .lights
        .iter()
        .filter(|l| light_position(l).is_some())
        .count();
    let emitters = tess
        .sides
        .iter()
        .filter(|s| s.emitted_radiance > 0.0)
        .count();
    let per_sample = (point_lights + emitters).max(1);
    (1..=DIRECT_REFINE)
        .rev()
        .find(|r| pixels * (eye_grid * r).pow(2) * per_sample <= DIRECT_WORK_MAX)
        .unwrap_or(1)
}

/// What one eye sample sees of emitters (`h0`) and of direct light at its point (`h1`).
fn direct_at_sample(
    scene: &Scene,
    tess: &Tessellation,
    emitters: &[&Side],
    s: &EyeSample,
    (origin_m, w, grid_len): (f64, f64, usize),
    (h0, h1): (&mut [f64], &mut [f64]),
    stats: &mut RenderStats,
) {
    let side = &tess.sides[s.side];
    let eye = scene.eye.position;
    for light in &scene.lights {
        let Light::Area {
            primitive,
            corner,
            u,
            v,
            normal,
            radiance,
            ..
        } = *light
        else {
            continue;
        };
        let delay = area_light_delay_m(scene);
        let on_it = side.primitive == primitive && side.emitted_radiance > 0.0;
        // A cell whose centre passes the light's plane before what it hits, outside the light,
        // may still cover part of the light with its edge.
        let towards = -normal.dot(s.point - eye);
        let height = normal.dot(eye - corner);
        let passes_in_front =
            !on_it && towards > 0.0 && height > 0.0 && height / towards < 1.0 - 1e-9;
        if !(on_it || passes_in_front) {
            continue;
        }
        let rect = LightRect {
            corner,
            u,
            v,
            normal,
        };
        match rect.cover(eye, &s.corner_points) {
            // Wholly on the light (or a degenerate footprint): the trapezoid over the cell,
            // which starts no earlier than the nearest of its centre, edges and corners.
            Some(cover) if on_it && cover.share >= 1.0 => {
                cell_on_emitter(s, eye, delay, origin_m, w, grid_len, radiance, h0)
            }
            None if on_it => cell_on_emitter(s, eye, delay, origin_m, w, grid_len, radiance, h0),
            // Partly on it: its share, spread over the distances of the covered part alone.
            Some(cover) if cover.share > 0.0 => DelayKernel::for_impulse(
                0.5 * (cover.near_m + cover.far_m) + delay - origin_m,
                cover.far_m - cover.near_m,
                w,
                grid_len,
            )
            .apply(&[1.0], 0..1, s.weight * cover.share * radiance, h0),
            _ => {}
        }
    }
    let scale = s.weight * side.albedo * FRAC_1_PI;
    if scale > 0.0 {
        direct_at_point(
            scene,
            emitters,
            s,
            side.normal,
            scale,
            origin_m,
            w,
            h1,
            stats,
        );
    }
}

/// Bounce 0 of an eye sample whose cell lies wholly on an emitter of radiance `radiance`: a
/// trapezoid over the cell's distances from the eye, starting no earlier than the nearest of
/// its centre, edge midpoints and corners (see `EyeSample::change`).
#[allow(clippy::too_many_arguments)]
fn cell_on_emitter(
    s: &EyeSample,
    eye: Vec3,
    delay_m: f64,
    origin_m: f64,
    w: f64,
    grid_len: usize,
    radiance: f64,
    h0: &mut [f64],
) {
    let (a, b, shift) = s.change(eye, |_| 0.0);
    DelayKernel::for_cell(s.distance_m + shift + delay_m - origin_m, a, b, w, grid_len).apply(
        &[1.0],
        0..1,
        s.weight * radiance,
        h0,
    );
}

/// Irradiance straight from the lights at one point (an eye sample), times `scale`, added to
/// `out` at the delay `eye_distance_m` + light path; the spread over the sample's footprint
/// (edges `foot_a`, `foot_b`) follows the gradient of the total path.
#[allow(clippy::too_many_arguments)]
fn direct_at_point(
    scene: &Scene,
    emitters: &[&Side],
    sample: &EyeSample,
    normal: Vec3,
    scale: f64,
    origin_m: f64,
    w: f64,
    out: &mut [f64],
    stats: &mut RenderStats,
) {
    let (x, eye_distance_m, eye) = (sample.point, sample.distance_m, scene.eye.position);
    let origin = x + normal * surface_offset(x);
    for light in &scene.lights {
        let Some(position) = light_position(light) else {
            continue;
        };
        stats.shadow_rays += 1;
        let Some((irradiance, r, delay_m)) = point_light_at(scene, light, x, normal) else {
            continue;
        };
        let (a, b, shift) = sample.change(eye, |p| (position - p).length());
        let arrival = eye_distance_m + r + shift + delay_m - origin_m;
        DelayKernel::for_cell(arrival, a, b, w, out.len()).apply(
            &[1.0],
            0..1,
            scale * irradiance,
            out,
        );
    }
    // Area emitters: exact point-to-polygon form factor from this point to each emitting side.
    for s in emitters {
        if s.normal.dot(x - s.center) <= 0.0 {
            continue;
        }
        let ff = point_to_polygon(x, normal, s.polygon());
        if ff <= 0.0 {
            continue;
        }
        stats.shadow_rays += 1;
        let target = s.center + s.normal * surface_offset(s.center);
        if scene.occluded(
            &Ray::new(origin, (target - origin).normalize()),
            (target - origin).length() * (1.0 - 1e-6),
        ) {
            continue;
        }
        let d = (s.center - x).length();
        let r_hat = (s.center - x) / d;
        let (ea, eb, _) = sample.change(eye, |p| (s.center - p).length());
        let spread =
            (ea * ea + eb * eb + r_hat.dot(s.edge_a).powi(2) + r_hat.dot(s.edge_b).powi(2)).sqrt();
        let arrival = eye_distance_m + d + area_light_delay_m(scene) - origin_m;
        DelayKernel::for_impulse(arrival, spread, w, out.len()).apply(
            &[1.0],
            0..1,
            scale * ff * PI * s.emitted_radiance,
            out,
        );
    }
}

/// Patch-averaged irradiance straight from the lights on one side, as a histogram.
pub fn direct_on_side(
    scene: &Scene,
    walk: &RegionWalk,
    sides: &[Side],
    side: &Side,
    (origin_m, w): (f64, f64),
    out: &mut [f64],
) {
    let m = DIRECT_SUBSAMPLES;
    let (a, b) = (side.edge_a / m as f64, side.edge_b / m as f64);
    let points = subsample_points(side, m);
    let share = 1.0 / points.len() as f64;
    for light in &scene.lights {
        let Some(position) = light_position(light) else {
            continue;
        };
        for &y in &points {
            let Some((irradiance, r, delay_m)) = point_light_at(scene, light, y, side.normal)
            else {
                continue;
            };
            let r_hat = (position - y) / r;
            let spread = (r_hat.dot(a).powi(2) + r_hat.dot(b).powi(2)).sqrt();
            DelayKernel::for_impulse(r + delay_m - origin_m, spread, w, out.len()).apply(
                &[1.0],
                0..1,
                share * irradiance,
                out,
            );
        }
    }
    // Area emitters onto this side.
    for s in sides {
        if s.emitted_radiance <= 0.0
            || s.normal.dot(side.center - s.center) <= 0.0
            || side.normal.dot(s.center - side.center) <= 0.0
        {
            continue;
        }
        let ff = point_to_polygon(side.center, side.normal, s.polygon());
        if ff <= 0.0 || !visible(scene, walk, side, s) {
            continue;
        }
        let d = (s.center - side.center).length();
        let r_hat = (s.center - side.center) / d;
        let spread = (r_hat.dot(s.edge_a).powi(2)
            + r_hat.dot(s.edge_b).powi(2)
            + r_hat.dot(side.edge_a).powi(2)
            + r_hat.dot(side.edge_b).powi(2))
        .sqrt();
        let arrival = d + area_light_delay_m(scene) - origin_m;
        DelayKernel::for_impulse(arrival, spread, w, out.len()).apply(
            &[1.0],
            0..1,
            ff * PI * s.emitted_radiance,
            out,
        );
    }
}

/// `m x m` points spread evenly over a side (folded into the triangle for triangular patches).
fn subsample_points(side: &Side, m: usize) -> Vec<Vec3> {
    let base = side.polygon[0];
    let triangle = side.vertex_count == 3;
    let mut points = Vec::with_capacity(m * m);
    for i in 0..m {
        for j in 0..m {
            let (s, t) = ((i as f64 + 0.5) / m as f64, (j as f64 + 0.5) / m as f64);
            let (s, t) = if triangle && s + t > 1.0 {
                (1.0 - s, 1.0 - t)
            } else {
                (s, t)
            };
            points.push(base + side.edge_a * s + side.edge_b * t);
        }
    }
    points
}
