//! The final gather for bounces 3 and up: what the eye sees of bounce k + 1 is gathered at eye
//! samples' own points from the patches' bounce-k radiosity, rather than read off the radiosity of
//! the patch each sample lands on.
//!
//! Reading the visible patch's radiosity gives every point of that patch the timing of its
//! centre, a first-order error in the time profile; gathering at the point measures each path from
//! the point itself. Later bounces are smooth over the image, so a coarser grid of eye samples
//! than bounces 1 and 2 use is enough. Each (sample, sender) pair keeps one combined delay kernel
//! with its form factor folded in; near senders are cut into leaves first (see `leaves`).

use super::EyeSample;
use super::form_factor::point_to_polygon;
use super::kernel::DelayKernel;
use super::leaves::{Leaf, for_each_leaf};
use super::patches::Side;
use crate::geometry::surface_offset;
use crate::scene::Scene;
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;

/// A leaf is split while its size exceeds this fraction of its distance to the gathering point.
const SPLIT_RATIO: f64 = 0.5;
/// Splits of a sender at most.
const MAX_SPLITS: u32 = 4;

/// One eye sample and the senders it sees.
pub struct GatherPoint {
    pixel: usize,
    /// Sender side index and its kernel, form factor and the receiver's albedo / pi and the
    /// sample's weight folded in.
    senders: Vec<(u32, DelayKernel)>,
}

/// The kernels from every sender to every gather sample (`sides` are the patch sides the samples
/// lie on; `senders_of` the sides that send, the same or their quarters).
pub fn gather_points(
    scene: &Scene,
    sides: &[Side],
    senders_of: &[Side],
    samples: &[EyeSample],
    grid_len: usize,
    w: f64,
) -> Vec<GatherPoint> {
    let eye = scene.eye.position;
    samples
        .par_iter()
        .map(|s| {
            let receiver = &sides[s.side];
            let scale = s.weight * receiver.albedo * FRAC_1_PI;
            let mut senders = Vec::new();
            if scale <= 0.0 {
                return GatherPoint {
                    pixel: s.pixel,
                    senders,
                };
            }
            let (x, n) = (s.point, receiver.normal);
            let origin = x + n * surface_offset(x);
            for (i, si) in senders_of.iter().enumerate() {
                if si.albedo <= 0.0
                    || si.normal.dot(x - si.center) <= 0.0
                    || !si.polygon().iter().any(|&p| n.dot(p - x) > 0.0)
                {
                    continue;
                }
                let mut combined: Option<(i64, Vec<f64>)> = None;
                let near = |l: &Leaf| l.size() > SPLIT_RATIO * (l.center() - x).length();
                for_each_leaf(Leaf::of_side(si), MAX_SPLITS, &near, &mut |leaf| {
                    let (polygon, count) = leaf.polygon();
                    let ff = point_to_polygon(x, n, &polygon[..count]);
                    if ff <= 0.0 {
                        return;
                    }
                    let c = leaf.center();
                    if !super::sees(scene, origin, c, si.normal) {
                        return;
                    }
                    let dist = (c - x).length();
                    let r_hat = (c - x) / dist;
                    let (ea, eb, _) = s.change(eye, |p| (c - p).length());
                    let spread = (ea * ea
                        + eb * eb
                        + r_hat.dot(leaf.edge_a).powi(2)
                        + r_hat.dot(leaf.edge_b).powi(2))
                    .sqrt();
                    let kernel = DelayKernel::new(s.distance_m + dist, spread, w, grid_len);
                    accumulate(&mut combined, &kernel, scale * ff);
                });
                if let Some((offset, weights)) = combined {
                    senders.push((i as u32, DelayKernel { offset, weights }));
                }
            }
            GatherPoint {
                pixel: s.pixel,
                senders,
            }
        })
        .collect()
}

/// An upper bound on the bytes `gather_points` would keep for `samples` and `senders_of`: per
/// sample and facing sender, the entry and its combined kernel's weights, which span at most the
/// sender's extent twice over (the spread of distances to its leaves and the leaves' own spreads)
/// plus the sample's footprint, in bins, and three bins of rounding.
pub fn kernel_bytes_bound(senders_of: &[Side], samples: &[EyeSample], w: f64) -> u128 {
    const ENTRY: u128 = 40;
    let extent: Vec<f64> = senders_of.iter().map(|s| 4.0 * s.radius()).collect();
    samples
        .par_iter()
        .map(|s| {
            let [c0, c1, c2, c3] = s.corner_points;
            let footprint = (c3 - c0).length().max((c2 - c1).length());
            senders_of
                .iter()
                .zip(&extent)
                .filter(|(si, _)| si.albedo > 0.0 && si.normal.dot(s.point - si.center) > 0.0)
                .map(|(_, e)| ENTRY + 8 * (((e + footprint) / w).ceil() as u128 + 3))
                .sum::<u128>()
        })
        .sum()
}

/// Add `scale x kernel` into the combined kernel `into`.
fn accumulate(into: &mut Option<(i64, Vec<f64>)>, kernel: &DelayKernel, scale: f64) {
    let (lo, hi) = (kernel.offset, kernel.offset + kernel.weights.len() as i64);
    let (offset, weights) = into.get_or_insert_with(|| (lo, Vec::new()));
    if lo < *offset {
        let mut grown = vec![0.0; (*offset - lo) as usize];
        grown.extend_from_slice(weights);
        *weights = grown;
        *offset = lo;
    }
    if hi > *offset + weights.len() as i64 {
        weights.resize((hi - *offset) as usize, 0.0);
    }
    for (q, wq) in kernel.weights.iter().enumerate() {
        weights[(lo - *offset) as usize + q] += scale * wq;
    }
}

/// Add what the gather points see of `radiosity` (per side, `grid_len` bins each; `active[i]` the
/// bins of side i that hold anything) to `layer` (per pixel, `grid_len` bins each).
pub fn gather(
    points: &[GatherPoint],
    radiosity: &[f64],
    active: &[std::ops::Range<usize>],
    grid_len: usize,
    layer: &mut [f64],
) {
    for batch in points.chunks(64) {
        let results: Vec<Vec<f64>> = batch
            .par_iter()
            .map(|g| {
                let mut out = vec![0.0; grid_len];
                for (i, kernel) in &g.senders {
                    let i = *i as usize;
                    let source = &radiosity[i * grid_len..(i + 1) * grid_len];
                    kernel.apply(source, active[i].clone(), 1.0, &mut out);
                }
                out
            })
            .collect();
        for (g, out) in batch.iter().zip(results) {
            let target = &mut layer[g.pixel * grid_len..(g.pixel + 1) * grid_len];
            target.iter_mut().zip(out).for_each(|(t, v)| *t += v);
        }
    }
}
