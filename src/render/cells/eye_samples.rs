//! The eye's directions, traced to the first surface: a regular grid per pixel, refined where
//! another surface comes close to what the eye sees.
//!
//! An eye sample stands for its cell of directions by its centre (and its footprint's spread of
//! path lengths). Where a second surface is near the point seen (the floor beside a wall), the
//! light the point gathers from it changes over distances of the order of that gap, in amount
//! and in delay, so a cell wider than the gap misdates and misweighs it; such cells are split in
//! four, down to a fixed depth, and each child keeps its share of the parent's weight.

use super::EyeSample;
use super::nearby::distance_to_other_surfaces;
use super::patches::Tessellation;
use crate::geometry::{Ray, Vec3};
use crate::render::RenderStats;
use crate::render::eye::eye_direction;
use crate::scene::{Region, Scene};

/// A cell is split while its footprint is wider than this fraction of the distance from the
/// point seen to the nearest other surface.
const SPLIT_RATIO: f64 = 0.5;

/// Refined samples at most, as a multiple of the plain grid's.
const SPLIT_BUDGET: usize = 8;

/// An `n x n` grid of directions per pixel, each cell split in four, up to `max_splits` times,
/// where its footprint is coarse against the gap to another surface.
pub fn eye_samples(
    scene: &Scene,
    tess: &Tessellation,
    n: usize,
    max_splits: u32,
    stats: &mut RenderStats,
) -> Vec<EyeSample> {
    // Where other surfaces are near almost everything seen (inside a closed box) the splits
    // would multiply the samples everywhere: take fewer splits until the refined grid stays
    // within SPLIT_BUDGET times the plain one.
    let plain = n * n * scene.eye.regions.len();
    let mut splits = max_splits;
    loop {
        let samples = refined_grid(scene, tess, n, splits, stats);
        if splits == 0 || samples.len() <= SPLIT_BUDGET * plain {
            return samples;
        }
        splits -= 1;
    }
}

fn refined_grid(
    scene: &Scene,
    tess: &Tessellation,
    n: usize,
    max_splits: u32,
    stats: &mut RenderStats,
) -> Vec<EyeSample> {
    let mut out = Vec::new();
    for pixel in 0..scene.eye.regions.len() {
        sample_rows(scene, tess, n, pixel, 0..n, max_splits, stats, &mut out);
    }
    out
}

/// The rows `rows` of pixel `pixel`'s plain `n x n` grid (no splits), for passes that trace
/// and consume their samples a few rows at a time rather than keeping the whole grid.
pub fn grid_rows(
    scene: &Scene,
    tess: &Tessellation,
    n: usize,
    pixel: usize,
    rows: std::ops::Range<usize>,
    stats: &mut RenderStats,
) -> Vec<EyeSample> {
    let mut out = Vec::with_capacity(rows.len() * n);
    sample_rows(scene, tess, n, pixel, rows, 0, stats, &mut out);
    out
}

/// The cells of rows `rows` of pixel `pixel`'s `n x n` grid, each split up to `max_splits`
/// times, appended to `out`.
#[allow(clippy::too_many_arguments)]
fn sample_rows(
    scene: &Scene,
    tess: &Tessellation,
    n: usize,
    pixel: usize,
    rows: std::ops::Range<usize>,
    max_splits: u32,
    stats: &mut RenderStats,
    out: &mut Vec<EyeSample>,
) {
    let cell = 1.0 / n as f64;
    let mut cell_sampler = CellSampler {
        scene,
        tess,
        pixel,
        region: &scene.eye.regions[pixel],
        stats,
        out,
    };
    for a in rows {
        for b in 0..n {
            let (u1, u2) = ((a as f64 + 0.5) * cell, (b as f64 + 0.5) * cell);
            cell_sampler.sample(u1, u2, cell, max_splits);
        }
    }
}

struct CellSampler<'a, 'r> {
    scene: &'a Scene,
    tess: &'a Tessellation,
    pixel: usize,
    region: &'r Region,
    stats: &'a mut RenderStats,
    out: &'a mut Vec<EyeSample>,
}

impl CellSampler<'_, '_> {
    /// Sample the cell of side `cell` centred on (u1, u2), or its four children if it is
    /// coarse against the gap and `splits` allows.
    fn sample(&mut self, u1: f64, u2: f64, cell: f64, splits: u32) {
        let Some(sample) = self.trace(u1, u2, cell) else {
            return;
        };
        if splits > 0 {
            let footprint = (sample.corner_points[3] - sample.corner_points[0])
                .length()
                .max((sample.corner_points[2] - sample.corner_points[1]).length());
            let primitive = self.tess.sides[sample.side].primitive;
            let gap = distance_to_other_surfaces(self.scene, primitive, sample.point);
            if footprint > SPLIT_RATIO * gap {
                let q = 0.25 * cell;
                for (du, dv) in [(-q, -q), (-q, q), (q, -q), (q, q)] {
                    self.sample(u1 + du, u2 + dv, 0.5 * cell, splits - 1);
                }
                return;
            }
        }
        self.out.push(sample);
    }

    /// The direction through (u1, u2) traced to the first surface, with its cell's footprint.
    fn trace(&mut self, u1: f64, u2: f64, cell: f64) -> Option<EyeSample> {
        let (scene, region) = (self.scene, self.region);
        let eye = &scene.eye;
        let dir = eye_direction(eye, region, u1, u2);
        self.stats.rays += 1;
        let ray = Ray::new(eye.position, dir.direction);
        let hit = scene.closest_hit(&ray, f64::INFINITY)?;
        let point = ray.at(hit.t);
        let side = self
            .tess
            .side_at(scene, hit.primitive, point, -dir.direction)?;
        // Footprint of the cell on the hit plane, from the directions at its edge midpoints.
        // The projection onto the plane needs a direction's line, not its length: on a film
        // rectangle that is the film point itself, without the normalisation and weight of
        // `eye_direction` (8 of the 9 directions of a sample).
        let height = hit.normal.dot(point - eye.position);
        let on_plane = |u: f64, v: f64| {
            let (u, v) = (u.clamp(0.0, 1.0), v.clamp(0.0, 1.0));
            let d = match *region {
                Region::Rect { u0, u1: ue, v0, v1 } => {
                    eye.forward + eye.right * (u0 + (ue - u0) * u) + eye.up * (v0 + (v1 - v0) * v)
                }
                Region::Cone { .. } => eye_direction(eye, region, u, v).direction,
            };
            let denom = hit.normal.dot(d);
            if denom * denom < 1e-24 * d.dot(d) {
                point
            } else {
                eye.position + d * (height / denom)
            }
        };
        let h = 0.5 * cell;
        let edge_points = [
            on_plane(u1 - h, u2),
            on_plane(u1 + h, u2),
            on_plane(u1, u2 - h),
            on_plane(u1, u2 + h),
        ];
        let corner_points = [
            on_plane(u1 - h, u2 - h),
            on_plane(u1 + h, u2 - h),
            on_plane(u1 - h, u2 + h),
            on_plane(u1 + h, u2 + h),
        ];
        let dist = |p: Vec3| (p - eye.position).length();
        let da = dist(edge_points[1]) - dist(edge_points[0]);
        let db = dist(edge_points[3]) - dist(edge_points[2]);
        Some(EyeSample {
            pixel: self.pixel,
            weight: dir.weight * cell * cell,
            point,
            side,
            distance_m: hit.t,
            distance_change_a: da,
            distance_change_b: db,
            edge_points,
            corner_points,
            to_eye: true,
        })
    }
}
