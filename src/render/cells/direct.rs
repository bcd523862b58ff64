//! Light straight from the lights: bounces 0 and 1 as the eye sees them, at a grid of eye
//! samples finer than the solver's (one shadow ray each, and most of the energy), and the first
//! irradiance I_1 averaged over each patch side.

use super::emitter_cover::LightRect;
use super::eye_samples::grid_rows;
use super::form_factor::point_to_polygon;
use super::kernel::DelayKernel;
use super::patches::{Side, Tessellation};
use super::{EyeSample, area_light_delay_m, light_position, point_light_at, visible};
use crate::geometry::{Ray, Vec3, surface_offset};
use crate::render::RenderStats;
use crate::scene::{Light, Scene};
use rayon::prelude::*;
use std::f64::consts::{FRAC_1_PI, PI};

/// Points per patch edge used to integrate the direct light over a patch.
const DIRECT_SUBSAMPLES: usize = 4;
/// How much finer than `--eye-grid` the grid for bounces 0 and 1 is, at most ...
const DIRECT_REFINE: usize = 8;
/// ... while it stays within this many shadow rays (eye samples over all pixels times the point
/// lights and emitting patch sides each one tests).
const DIRECT_WORK_MAX: usize = 1 << 22;
/// Rows of the refined grid per work item: its samples are traced, used and dropped together.
const ROWS_PER_ITEM: usize = 8;
/// Work items whose histograms are held at once.
const ITEMS_PER_BATCH: usize = 64;

/// Bounce 0 into `layer0` and bounce 1 into `layer1` (per pixel, `grid.2` bins each; `grid` is
/// the origin, bin width and length of the time grid). The eye grid is `eye_grid` refined up to
/// DIRECT_REFINE times where that stays within DIRECT_WORK_MAX shadow rays; unrefined, the eye
/// samples `samples` (split near other surfaces) serve.
#[allow(clippy::too_many_arguments)]
pub fn eye_direct(
    scene: &Scene,
    tess: &Tessellation,
    samples: &[EyeSample],
    eye_grid: usize,
    grid: (f64, f64, usize),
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
    let refine = direct_refinement(scene, tess, eye_grid);
    let n = eye_grid * refine;
    // Work items: (pixel, rows of its refined grid), or (pixel, its samples) unrefined; the
    // samples come in pixel order.
    let items: Vec<(usize, std::ops::Range<usize>)> = if refine > 1 {
        (0..pixels)
            .flat_map(|p| {
                (0..n)
                    .step_by(ROWS_PER_ITEM)
                    .map(move |r| (p, r..(r + ROWS_PER_ITEM).min(n)))
            })
            .collect()
    } else {
        let mut by_pixel = Vec::new();
        let mut start = 0;
        while start < samples.len() {
            let p = samples[start].pixel;
            let end = start + samples[start..].iter().take_while(|s| s.pixel == p).count();
            by_pixel.push((p, start..end));
            start = end;
        }
        by_pixel
    };
    let grid_len = grid.2;
    for batch in items.chunks(ITEMS_PER_BATCH) {
        let parts: Vec<(usize, Vec<f64>, Vec<f64>, RenderStats)> = batch
            .par_iter()
            .map(|(pixel, range)| {
                let mut local = RenderStats::default();
                let traced;
                let these = if refine > 1 {
                    traced = grid_rows(scene, tess, n, *pixel, range.clone(), &mut local);
                    &traced[..]
                } else {
                    &samples[range.clone()]
                };
                let (mut h0, mut h1) = (vec![0.0; grid_len], vec![0.0; grid_len]);
                for s in these {
                    direct_at_sample(
                        scene,
                        tess,
                        &emitters,
                        s,
                        grid,
                        (&mut h0, &mut h1),
                        &mut local,
                    );
                }
                (*pixel, h0, h1, local)
            })
            .collect();
        for (pixel, h0, h1, local) in parts {
            let span = pixel * grid_len..(pixel + 1) * grid_len;
            layer0[span.clone()]
                .iter_mut()
                .zip(h0)
                .for_each(|(t, v)| *t += v);
            layer1[span].iter_mut().zip(h1).for_each(|(t, v)| *t += v);
            stats.add(&local);
        }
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
    sides: &[Side],
    side: &Side,
    origin_m: f64,
    w: f64,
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
        if ff <= 0.0 || !visible(scene, side, s) {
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
