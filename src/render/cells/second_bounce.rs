//! Bounce 2 gathered at each eye sample for scenes lit by point lights and lasers: light -> a
//! piece of a patch -> the eye sample's own point -> eye, with no patch averaging at the receiver.
//!
//! Each sender patch is cut into leaves where it is coarse against its distance to the gathering
//! point (see `leaves`), and each leaf is integrated by a small Gauss rule: the exact
//! point-to-polygon form factor gives the leaf's share, and the Gauss points, weighted by the
//! point-to-point kernel and the tabulated irradiance (see `lattice`), give the irradiance that
//! share carries and the point its path length is measured from. Taking the patch's mean
//! irradiance and its centre's delay instead is a first-order error: the form factor and the
//! irradiance both peak toward the corner and under the light, and so do the short paths.

use super::EyeSample;
use super::kernel::DelayKernel;
use super::lattice::IrradianceLattice;
use super::leaves::{Leaf, for_each_leaf};
use super::patches::Side;
use crate::geometry::{Vec3, surface_offset};
use crate::render::RenderStats;
use crate::render::cells::form_factor::point_to_polygon;
use crate::scene::{Light, Scene};
use crate::units::path_m_from_s;
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;
use std::sync::atomic::{AtomicU64, Ordering};

/// A leaf is split while its size exceeds this fraction of its distance to the gathering point
/// (where the form factor varies across it) ...
const NEAR_POINT_RATIO: f64 = 0.5;
/// ... or this fraction of its distance to a light (where the path length curves across it:
/// the time profile needs this finer split more than the energy does).
const NEAR_LIGHT_RATIO: f64 = 0.2;
/// Splits of a patch at most (leaves down to 1/64 of the patch where it touches the point).
const MAX_SPLITS: u32 = 6;
/// Lattice intervals per patch edge for the tabulated irradiance.
const LATTICE_INTERVALS: usize = 32;

/// Gauss points of a leaf in its own (edge_a, edge_b) coordinates, with weights summing to 1:
/// the 2 x 2 product rule on a parallelogram, the 3-point interior rule on a triangle.
fn gauss_points(triangle: bool) -> &'static [(f64, f64, f64)] {
    const G0: f64 = 0.211_324_865_405_187_1; // (1 - 1/sqrt 3) / 2
    const G1: f64 = 0.788_675_134_594_812_9;
    const PARALLELOGRAM: [(f64, f64, f64); 4] = [
        (G0, G0, 0.25),
        (G0, G1, 0.25),
        (G1, G0, 0.25),
        (G1, G1, 0.25),
    ];
    const THIRD: f64 = 1.0 / 3.0;
    const TRIANGLE: [(f64, f64, f64); 3] = [
        (1.0 / 6.0, 1.0 / 6.0, THIRD),
        (2.0 / 3.0, 1.0 / 6.0, THIRD),
        (1.0 / 6.0, 2.0 / 3.0, THIRD),
    ];
    if triangle { &TRIANGLE } else { &PARALLELOGRAM }
}

/// A point light as bounce 2 sees it.
struct PointLight {
    position: Vec3,
    /// Emission delay, metres of path.
    delay_m: f64,
}

/// The senders of bounce 2 with the irradiance of each point light tabulated on them: built
/// once per render and shared by the gathers at the eye samples and at the patches.
pub struct LitSenders<'a> {
    senders: &'a [Side],
    point_lights: Vec<PointLight>,
    /// Per sender, (index into `point_lights`, its lattice) for each light that reaches it.
    lattices: Vec<Vec<(usize, IrradianceLattice)>>,
}

impl<'a> LitSenders<'a> {
    pub fn new(scene: &Scene, senders: &'a [Side], stats: &mut RenderStats) -> Self {
        let lights: Vec<(&Light, PointLight)> = scene
            .lights
            .iter()
            .filter_map(|l| match *l {
                Light::Point {
                    position, emission, ..
                }
                | Light::Laser {
                    position, emission, ..
                } => Some((
                    l,
                    PointLight {
                        position,
                        delay_m: path_m_from_s(emission.support_s().0),
                    },
                )),
                Light::Area { .. } => None,
            })
            .collect();
        let lattices: Vec<Vec<(usize, IrradianceLattice)>> = senders
            .par_iter()
            .map(|side| {
                if side.albedo <= 0.0 {
                    return Vec::new();
                }
                let root = Leaf::of_side(side);
                lights
                    .iter()
                    .enumerate()
                    .filter_map(|(k, (light, _))| {
                        IrradianceLattice::new(scene, light, &root, side.normal, LATTICE_INTERVALS)
                            .map(|l| (k, l))
                    })
                    .collect()
            })
            .collect();
        stats.shadow_rays += lattices
            .iter()
            .map(|l| (l.len() * (LATTICE_INTERVALS + 1).pow(2)) as u64)
            .sum::<u64>();
        LitSenders {
            senders,
            point_lights: lights.into_iter().map(|(_, p)| p).collect(),
            lattices,
        }
    }
}

#[allow(clippy::too_many_arguments)]
pub fn second_bounce_from_point_lights(
    scene: &Scene,
    sides: &[Side],
    lit: &LitSenders,
    samples: &[EyeSample],
    origin_m: f64,
    grid_len: usize,
    w: f64,
    layer: &mut [f64],
    stats: &mut RenderStats,
) {
    let (senders, point_lights, lattices) = (lit.senders, &lit.point_lights, &lit.lattices);
    let eye = scene.eye.position;
    let rays = AtomicU64::new(0);
    for batch in samples.chunks(256) {
        let results: Vec<(usize, Vec<f64>)> = batch
            .par_iter()
            .map(|s| {
                let mut hist = SparseHistogram::new(grid_len);
                let receiver = &sides[s.side];
                // An eye sample turns irradiance into the radiance it sends to the eye; a patch
                // point keeps the irradiance.
                let scale = if s.to_eye {
                    s.weight * receiver.albedo * FRAC_1_PI
                } else {
                    s.weight
                };
                if scale <= 0.0 {
                    return (0, Vec::new());
                }
                let (x, n) = (s.point, receiver.normal);
                let origin = x + n * surface_offset(x);
                for (i, si) in senders.iter().enumerate() {
                    if lattices[i].is_empty() {
                        continue;
                    }
                    // A plane is seen from one side only; the part of the patch behind the
                    // receiver's tangent plane is clipped by the form factor.
                    if si.normal.dot(x - si.center) <= 0.0
                        || !si.polygon().iter().any(|&p| n.dot(p - x) > 0.0)
                    {
                        continue;
                    }
                    let near_point = |l: &Leaf| {
                        let c = l.center();
                        let to_light = point_lights
                            .iter()
                            .map(|pl| (pl.position - c).length())
                            .fold(f64::INFINITY, f64::min);
                        l.size() > NEAR_POINT_RATIO * (c - x).length()
                            || l.size() > NEAR_LIGHT_RATIO * to_light
                    };
                    for_each_leaf(Leaf::of_side(si), MAX_SPLITS, &near_point, &mut |leaf| {
                        let (polygon, count) = leaf.polygon();
                        let ff = point_to_polygon(x, n, &polygon[..count]);
                        if ff <= 0.0 {
                            return;
                        }
                        rays.fetch_add(1, Ordering::Relaxed);
                        let c = leaf.center();
                        if !super::sees(scene, origin, c, si.normal) {
                            return;
                        }
                        let points = gauss_points(leaf.triangle);
                        // The eye leg's change over the sample's footprint, toward this leaf.
                        let (ea, eb, _) = s.change(eye, |p| (c - p).length());
                        for (k, lattice) in &lattices[i] {
                            let light = &point_lights[*k];
                            // The leaf's share, split between its Gauss points by the
                            // point-to-point kernel times the irradiance there; each point
                            // spreads its part over its quarter of the leaf.
                            let (mut kernel_sum, mut carried) = (0.0, 0.0);
                            for &(u, v, g) in points {
                                let y = leaf.base + leaf.edge_a * u + leaf.edge_b * v;
                                let d = y - x;
                                let r2 = d.length_squared();
                                let kernel = g * (n.dot(d).max(0.0) * si.normal.dot(-d).max(0.0))
                                    / (r2 * r2);
                                let e = kernel * lattice.at(y);
                                kernel_sum += kernel;
                                carried += e;
                            }
                            if carried <= 0.0 || kernel_sum <= 0.0 {
                                continue;
                            }
                            let irradiance = carried / kernel_sum;
                            // The change of the path length across the leaf along each edge,
                            // measured between opposite edge midpoints, spread as a trapezoid
                            // about the leaf's centre (its curvature is kept small by the split
                            // near the light).
                            let total = |y: Vec3| (y - x).length() + (y - light.position).length();
                            let (ha, hb) = (0.5 * leaf.edge_a, 0.5 * leaf.edge_b);
                            let a = (total(c + ha) - total(c - ha)).hypot(ea);
                            let b = (total(c + hb) - total(c - hb)).hypot(eb);
                            let arrival = s.distance_m + total(c) + light.delay_m - origin_m;
                            let kernel = DelayKernel::for_cell(arrival, a, b, w, grid_len);
                            hist.add(&kernel, scale * ff * si.albedo * irradiance);
                        }
                    });
                }
                hist.into_parts()
            })
            .collect();
        for (s, (first, values)) in batch.iter().zip(results) {
            let out = &mut layer[s.pixel * grid_len..(s.pixel + 1) * grid_len];
            for (q, v) in values.into_iter().enumerate() {
                out[first + q] += v;
            }
        }
    }
    stats.shadow_rays += rays.into_inner();
}

/// A histogram on the grid that stores only the bins between the first and last it was given.
struct SparseHistogram {
    grid_len: usize,
    first: usize,
    values: Vec<f64>,
}

impl SparseHistogram {
    fn new(grid_len: usize) -> Self {
        SparseHistogram {
            grid_len,
            first: 0,
            values: Vec::new(),
        }
    }

    /// Add `value` spread by `kernel` (bins outside the grid are dropped).
    fn add(&mut self, kernel: &DelayKernel, value: f64) {
        let lo = kernel.offset.max(0) as usize;
        let hi = ((kernel.offset + kernel.weights.len() as i64).max(0) as usize).min(self.grid_len);
        if lo >= hi {
            return;
        }
        if self.values.is_empty() {
            self.first = lo;
            self.values.resize(hi - lo, 0.0);
        } else if lo < self.first {
            let mut grown = vec![0.0; self.first - lo];
            grown.extend_from_slice(&self.values);
            self.values = grown;
            self.first = lo;
        }
        if hi > self.first + self.values.len() {
            self.values.resize(hi - self.first, 0.0);
        }
        for bin in lo..hi {
            let q = (bin as i64 - kernel.offset) as usize;
            self.values[bin - self.first] += kernel.weights[q] * value;
        }
    }

    fn into_parts(self) -> (usize, Vec<f64>) {
        (self.first, self.values)
    }
}
