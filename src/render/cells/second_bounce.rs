//! Bounce 2 gathered at each eye sample for scenes lit by point lights and lasers: light -> a
//! piece of a patch -> the eye sample's own point -> eye, with no patch averaging at the receiver.
//!
//! Each sender patch is cut into leaves where it is coarse against its distance to the light
//! (once per render: that split is the same for every receiver) and further where it is coarse
//! against its distance to the gathering point (see `leaves`). Each leaf is integrated over its
//! four quarters: the form factor gives the leaf's share (exact point-to-polygon where the leaf
//! is near, the point-to-point kernel at the quarters' centres where it is far), and each quarter
//! carries its part of that share, weighted by the kernel times the tabulated irradiance (see
//! `lattice`), at its own path length. Taking the patch's mean irradiance and its centre's delay
//! instead is a first-order error: the form factor and the irradiance both peak toward the corner
//! and under the light, and so do the short paths.

use super::EyeSample;
use super::kernel::DelayKernel;
use super::lattice::IrradianceLattice;
use super::leaves::Leaf;
use super::patches::Side;
use crate::geometry::{Vec3, surface_offset};
use crate::render::RenderStats;
use crate::render::cells::form_factor::{point_kernel, point_to_polygon};
use crate::scene::{Light, Scene};
use crate::units::path_m_from_s;
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;
use std::sync::atomic::{AtomicU64, Ordering};

/// A leaf is split while its size exceeds this fraction of its distance to the gathering point
/// (where the form factor varies across it) ...
const NEAR_POINT_RATIO: f64 = 0.5;
/// ... or a fraction of its distance to a light (where the irradiance and the path length vary
/// across it): this one at an eye grid of NEAR_LIGHT_GRID or coarser, shrinking as the square
/// root of the grid's cell beyond it. The leaves' quadrature error in bounce 2 is then of the
/// order of the eye samples' (bounce 2 is gathered at them) and keeps falling with effort,
/// where a fixed ratio would leave a floor (0.25% of bounce 2 on the corner at 0.3).
const NEAR_LIGHT_RATIO: f64 = 0.3;
const NEAR_LIGHT_GRID: usize = 32;

/// The light-driven split's ratio for an eye grid of `eye_grid` per pixel edge.
pub fn near_light_ratio(eye_grid: usize) -> f64 {
    NEAR_LIGHT_RATIO * (NEAR_LIGHT_GRID as f64 / eye_grid.max(NEAR_LIGHT_GRID) as f64).sqrt()
}
/// A leaf smaller than this fraction of its distance to the gathering point takes its form factor
/// from the point-to-point kernel at its quarters' centres (a midpoint rule whose relative error
/// is of the order of the square of this ratio over 16) instead of the exact polygon formula.
const FAR_RATIO: f64 = 0.2;
/// Splits of a patch at most (leaves down to 1/64 of the patch where it touches the point).
const MAX_SPLITS: u32 = 6;
/// Lattice intervals per patch edge for the tabulated irradiance.
const LATTICE_INTERVALS: usize = 32;

/// A point light as bounce 2 sees it.
struct PointLight {
    position: Vec3,
    /// Emission delay, metres of path.
    delay_m: f64,
}

/// What one light gives a leaf's quarters: irradiance and the length of the light's leg.
#[derive(Clone, Copy)]
struct QuarterLight {
    light: usize,
    irradiance: [f64; 4],
    leg_m: [f64; 4],
}

/// A leaf of a sender as the light alone splits it, with what each light gives its quarters.
struct LitLeaf {
    leaf: Leaf,
    /// Splits from the sender's root.
    depth: u32,
    lights: Vec<QuarterLight>,
}

/// The senders of bounce 2 with the irradiance of each point light tabulated on them and their
/// light-driven leaves: built once per render and shared by the gathers at the eye samples and
/// at the patches.
pub struct LitSenders<'a> {
    senders: &'a [Side],
    point_lights: Vec<PointLight>,
    /// Per sender, (index into `point_lights`, its lattice) for each light that reaches it.
    lattices: Vec<Vec<(usize, IrradianceLattice)>>,
    /// Per sender, its leaves split against the distance to the lights.
    leaves: Vec<Vec<LitLeaf>>,
    /// See `near_light_ratio`.
    near_light_ratio: f64,
}

impl<'a> LitSenders<'a> {
    /// `near_light_ratio`: see the function of that name.
    pub fn new(
        scene: &Scene,
        senders: &'a [Side],
        near_light_ratio: f64,
        stats: &mut RenderStats,
    ) -> Self {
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
        let point_lights: Vec<PointLight> = lights.into_iter().map(|(_, p)| p).collect();
        let leaves = senders
            .par_iter()
            .zip(&lattices)
            .map(|(side, lattices)| {
                let mut out = Vec::new();
                if lattices.is_empty() {
                    return out;
                }
                split_leaves(
                    Leaf::of_side(side),
                    0,
                    &|l| near_light(&point_lights, l, near_light_ratio),
                    &mut |leaf, depth| {
                        out.push(LitLeaf {
                            leaf: *leaf,
                            depth,
                            lights: quarter_lights(leaf, lattices, &point_lights),
                        })
                    },
                );
                out
            })
            .collect();
        LitSenders {
            senders,
            point_lights,
            lattices,
            leaves,
            near_light_ratio,
        }
    }
}

/// Whether a leaf is coarse against its distance to the nearest light.
fn near_light(lights: &[PointLight], l: &Leaf, ratio: f64) -> bool {
    let c = l.center();
    let to_light = lights
        .iter()
        .map(|pl| (pl.position - c).length())
        .fold(f64::INFINITY, f64::min);
    l.size() > ratio * to_light
}

/// Visit the leaves of `root` (at `depth` splits from its patch) with their depth: split in four
/// while `too_coarse` says so, at most MAX_SPLITS from the patch.
fn split_leaves(
    root: Leaf,
    depth: u32,
    too_coarse: &impl Fn(&Leaf) -> bool,
    visit: &mut impl FnMut(&Leaf, u32),
) {
    if depth < MAX_SPLITS && too_coarse(&root) {
        let (children, count) = root.children();
        // Halvings of slivers do not count as splits (see `Leaf::children`).
        let depth = if count == 4 { depth + 1 } else { depth };
        for child in &children[..count] {
            split_leaves(*child, depth, too_coarse, visit);
        }
    } else {
        visit(&root, depth);
    }
}

/// What each light that reaches the sender gives the leaf's quarter centres.
fn quarter_lights(
    leaf: &Leaf,
    lattices: &[(usize, IrradianceLattice)],
    lights: &[PointLight],
) -> Vec<QuarterLight> {
    let points = leaf.quarter_centres();
    lattices
        .iter()
        .map(|(k, lattice)| {
            let mut q = QuarterLight {
                light: *k,
                irradiance: [0.0; 4],
                leg_m: [0.0; 4],
            };
            for (j, &y) in points.iter().enumerate() {
                q.irradiance[j] = lattice.at(y);
                q.leg_m[j] = (lights[*k].position - y).length();
            }
            q
        })
        .collect()
}

/// One receiving point's gather: everything that does not change from leaf to leaf.
struct Receiver<'s> {
    sample: &'s EyeSample,
    x: Vec3,
    normal: Vec3,
    /// x lifted off its surface, where its visibility rays start.
    origin: Vec3,
    eye: Vec3,
    scale: f64,
    origin_m: f64,
    w: f64,
    grid_len: usize,
    near_light_ratio: f64,
}

impl Receiver<'_> {
    /// Add what `leaf` of `sender` gives this receiver through each light in `lights`.
    #[allow(clippy::too_many_arguments)]
    fn gather_leaf(
        &self,
        scene: &Scene,
        sender: &Side,
        leaf: &Leaf,
        lights: &[QuarterLight],
        point_lights: &[PointLight],
        hist: &mut SparseHistogram,
        rays: &AtomicU64,
    ) {
        let (x, n) = (self.x, self.normal);
        let c = leaf.center();
        let dist = (c - x).length();
        let at = leaf.quarter_centres();
        // The point-to-point kernel cos cos / r^2 at each quarter centre.
        let mut kernel = [0.0; 4];
        for (q, &y) in at.iter().enumerate() {
            kernel[q] = point_kernel(x, n, y, sender.normal);
        }
        let kernel_sum: f64 = kernel.iter().sum();
        if kernel_sum <= 0.0 {
            return;
        }
        let (polygon, count) = leaf.polygon();
        // Far and wholly in front of the receiver: the midpoint rule over the quarters is good
        // to O(FAR_RATIO^2); otherwise (near, or cut by the receiver's tangent plane) exact.
        let in_front = polygon[..count].iter().all(|&p| n.dot(p - x) > 0.0);
        let ff = if in_front && leaf.size() < FAR_RATIO * dist {
            leaf.area() * FRAC_1_PI * 0.25 * kernel_sum
        } else {
            point_to_polygon(x, n, &polygon[..count])
        };
        if ff <= 0.0 {
            return;
        }
        rays.fetch_add(1, Ordering::Relaxed);
        if !super::sees(scene, self.origin, c, sender.normal) {
            return;
        }
        // The eye leg's change over the sample's footprint, toward this leaf.
        let (ea, eb, _) = self.sample.change(self.eye, |p| (c - p).length());
        // Change of the receiver's leg across a quarter, along each edge: half the leaf's.
        let (ha, hb) = (0.5 * leaf.edge_a, 0.5 * leaf.edge_b);
        let leg = |y: Vec3| (y - x).length();
        let (ra, rb) = (
            0.5 * (leg(c + ha) - leg(c - ha)),
            0.5 * (leg(c + hb) - leg(c - hb)),
        );
        for ql in lights {
            let light = &point_lights[ql.light];
            let light_leg = |y: Vec3| (y - light.position).length();
            // The path length's change across a quarter (its curvature is kept small by the
            // split near the light), with the eye leg's over the footprint.
            let a = (ra + 0.5 * (light_leg(c + ha) - light_leg(c - ha))).hypot(ea);
            let b = (rb + 0.5 * (light_leg(c + hb) - light_leg(c - hb))).hypot(eb);
            let mut arrival = [0.0; 4];
            let mut carried = [0.0; 4];
            for q in 0..4 {
                carried[q] = kernel[q] * ql.irradiance[q];
                arrival[q] =
                    self.sample.distance_m + (at[q] - x).length() + ql.leg_m[q] + light.delay_m
                        - self.origin_m;
            }
            let carried_sum: f64 = carried.iter().sum();
            if carried_sum <= 0.0 {
                continue;
            }
            let value = self.scale * ff * sender.albedo / kernel_sum;
            if a.abs() + b.abs() < 0.5 * self.w {
                // The whole leaf spans under a bin: one kernel at its energy-weighted arrival
                // with the leaf's spread keeps the quarters' lean at a quarter of the cost.
                let mean = carried
                    .iter()
                    .zip(&arrival)
                    .map(|(c, t)| c * t)
                    .sum::<f64>()
                    / carried_sum;
                hist.add_cell(
                    mean,
                    2.0 * a,
                    2.0 * b,
                    self.w,
                    self.grid_len,
                    value * carried_sum,
                );
                continue;
            }
            for q in 0..4 {
                if carried[q] > 0.0 {
                    hist.add_cell(arrival[q], a, b, self.w, self.grid_len, value * carried[q]);
                }
            }
        }
    }

    /// Gather from `lit` (its precomputed light-driven split), splitting further where it is
    /// coarse against the distance to this receiver.
    #[allow(clippy::too_many_arguments)]
    fn gather_lit_leaf(
        &self,
        scene: &Scene,
        sender: &Side,
        lit: &LitLeaf,
        lattices: &[(usize, IrradianceLattice)],
        point_lights: &[PointLight],
        hist: &mut SparseHistogram,
        rays: &AtomicU64,
    ) {
        let near_point = |l: &Leaf| l.size() > NEAR_POINT_RATIO * (l.center() - self.x).length();
        if lit.depth >= MAX_SPLITS || !near_point(&lit.leaf) {
            self.gather_leaf(
                scene,
                sender,
                &lit.leaf,
                &lit.lights,
                point_lights,
                hist,
                rays,
            );
            return;
        }
        let coarse = |l: &Leaf| near_point(l) || near_light(point_lights, l, self.near_light_ratio);
        split_leaves(lit.leaf, lit.depth, &coarse, &mut |leaf, _| {
            let lights = quarter_lights(leaf, lattices, point_lights);
            self.gather_leaf(scene, sender, leaf, &lights, point_lights, hist, rays);
        });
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
                let r = Receiver {
                    sample: s,
                    x,
                    normal: n,
                    origin: x + n * surface_offset(x),
                    eye: scene.eye.position,
                    scale,
                    origin_m,
                    w,
                    grid_len,
                    near_light_ratio: lit.near_light_ratio,
                };
                for (i, si) in lit.senders.iter().enumerate() {
                    if lit.lattices[i].is_empty() {
                        continue;
                    }
                    // A plane is seen from one side only; the part of the patch behind the
                    // receiver's tangent plane is clipped by the form factor.
                    if si.normal.dot(x - si.center) <= 0.0
                        || !si.polygon().iter().any(|&p| n.dot(p - x) > 0.0)
                    {
                        continue;
                    }
                    for leaf in &lit.leaves[i] {
                        r.gather_lit_leaf(
                            scene,
                            si,
                            leaf,
                            &lit.lattices[i],
                            &lit.point_lights,
                            &mut hist,
                            &rays,
                        );
                    }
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
    /// Reused for each kernel's weights.
    scratch: Vec<f64>,
}

impl SparseHistogram {
    fn new(grid_len: usize) -> Self {
        SparseHistogram {
            grid_len,
            first: 0,
            values: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Add `value` spread by the cell kernel `DelayKernel::for_cell` would build, without
    /// allocating one.
    fn add_cell(&mut self, arrival: f64, a: f64, b: f64, w: f64, bins: usize, value: f64) {
        let mut weights = std::mem::take(&mut self.scratch);
        let offset = DelayKernel::cell_weights_into(arrival, a, b, w, bins, &mut weights);
        self.add_weights(offset, &weights, value);
        self.scratch = weights;
    }

    /// Add `value` spread by `weights` from bin `offset` (bins outside the grid are dropped).
    fn add_weights(&mut self, offset: i64, weights: &[f64], value: f64) {
        let lo = offset.max(0) as usize;
        let hi = ((offset + weights.len() as i64).max(0) as usize).min(self.grid_len);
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
            let q = (bin as i64 - offset) as usize;
            self.values[bin - self.first] += weights[q] * value;
        }
    }

    fn into_parts(self) -> (usize, Vec<f64>) {
        (self.first, self.values)
    }
}
