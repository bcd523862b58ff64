//! The final gather for bounces 3 and up: what the eye sees of bounce k + 1 is gathered at eye
//! samples' own points from the patches' bounce-k radiosity, rather than read off the radiosity of
//! the patch each sample lands on.
//!
//! Reading the visible patch's radiosity gives every point of that patch the timing of its
//! centre, a first-order error in the time profile; gathering at the point measures each path from
//! the point itself. Later bounces are smooth over the image, so a coarser grid of eye samples
//! than bounces 1 and 2 use is enough. The samples of a pixel are summed into one delay kernel
//! per sender, with the form factors folded in, built once and applied at every bounce; near
//! senders are cut into leaves first (see `leaves`).

use super::EyeSample;
use super::form_factor::{point_to_polygon, weighted_distance_sums};
use super::kernel::DelayKernel;
use super::leaves::{Leaf, for_each_leaf};
use super::patches::Side;
use crate::geometry::{Vec3, surface_offset};
use crate::scene::Scene;
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;

/// A leaf is split while its size exceeds this fraction of its distance to the gathering point.
const SPLIT_RATIO: f64 = 0.5;
/// Splits of a sender at most.
const MAX_SPLITS: u32 = 4;

/// What one pixel sees of every sender: the sum over the pixel's gather samples of each
/// sample's kernel from that sender. The eye sees only each pixel's sum over its samples, and
/// the gather is linear in the radiosity, so one combined kernel per (pixel, sender) gives the
/// same result as a kernel per (sample, sender) at a fraction of the cost per bounce: samples
/// can then be refined as finely as their one-off construction allows.
pub struct PixelGather {
    pixel: usize,
    /// Sender index and its combined kernel, with form factors, the receivers' albedo / pi and
    /// the samples' weights folded in.
    senders: Vec<(u32, DelayKernel)>,
}

/// The samples of each pixel, by index into `samples`, for the pixels that have any.
fn samples_by_pixel(samples: &[EyeSample]) -> Vec<(usize, Vec<usize>)> {
    let mut by_pixel: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for (k, s) in samples.iter().enumerate() {
        by_pixel.entry(s.pixel).or_default().push(k);
    }
    by_pixel.into_iter().collect()
}

/// Whether sample `s` (on a surface facing `n`) can receive from sender `si`: the sender has
/// radiosity to give, faces the sample's point and is at least partly in front of it.
fn receives_from(s: &EyeSample, n: Vec3, si: &Side) -> bool {
    si.albedo > 0.0
        && si.normal.dot(s.point - si.center) > 0.0
        && si.polygon().iter().any(|&p| n.dot(p - s.point) > 0.0)
}

/// The combined kernels from every sender in `senders_of` to every pixel's gather samples
/// (`sides` are the patch sides the samples lie on; `senders_of` the sides that send, the same
/// or their quarters).
pub fn gather_points(
    scene: &Scene,
    sides: &[Side],
    senders_of: &[Side],
    samples: &[EyeSample],
    grid_len: usize,
    w: f64,
) -> Vec<PixelGather> {
    let eye = scene.eye.position;
    let pixels = samples_by_pixel(samples);
    let n_senders = senders_of.len();
    // One work item per (pixel, sender): a one-pixel eye still keeps every core busy.
    let kernels: Vec<Option<DelayKernel>> = (0..pixels.len() * n_senders)
        .into_par_iter()
        .map(|item| {
            let (members, i) = (&pixels[item / n_senders].1, item % n_senders);
            let si = &senders_of[i];
            let mut combined: Option<(i64, Vec<f64>)> = None;
            for &k in members {
                let s = &samples[k];
                let receiver = &sides[s.side];
                let scale = s.weight * receiver.albedo * FRAC_1_PI;
                let (x, n) = (s.point, receiver.normal);
                if scale <= 0.0 || !receives_from(s, n, si) {
                    continue;
                }
                let origin = x + n * surface_offset(x);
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
                    let mean = energy_weighted_distance(&leaf, x, n, si.normal).unwrap_or(dist);
                    let kernel = DelayKernel::new(s.distance_m + mean, spread, w, grid_len);
                    accumulate(&mut combined, &kernel, scale * ff);
                });
            }
            combined.map(|(offset, weights)| DelayKernel { offset, weights })
        })
        .collect();
    let mut kernels = kernels.into_iter();
    pixels
        .iter()
        .map(|(pixel, _)| PixelGather {
            pixel: *pixel,
            senders: (0..n_senders as u32)
                .zip(kernels.by_ref().take(n_senders))
                .filter_map(|(i, k)| k.map(|k| (i, k)))
                .collect(),
        })
        .collect()
}

/// The distance from `x` (on a surface facing `n`) to a leaf, averaged over the leaf with the
/// weights its light reaches `x` with (the point-to-point kernel at its quarters' centres), or
/// `None` where no quarter centre is in front of `x`. The distance to the leaf's centre would
/// date the whole leaf late: the kernel grows toward the part of the leaf nearest `x`, which is
/// also the part with the shortest paths.
fn energy_weighted_distance(leaf: &Leaf, x: Vec3, n: Vec3, sender_normal: Vec3) -> Option<f64> {
    let (weight, weighted) = weighted_distance_sums(x, n, &leaf.quarter_centres(), sender_normal);
    (weight > 0.0).then(|| weighted / weight)
}

/// An upper bound on the bytes `gather_points` would keep for `samples` and `senders_of`: per
/// pixel and sender facing any of its samples, the entry and its combined kernel's weights,
/// which span at most the range of the samples' eye distances plus their distances to the
/// sender's centre, widened on each side by the sender's extent twice over (the spread of
/// distances to its leaves and the leaves' own spreads) and the sample's footprint, in bins,
/// and three bins of rounding.
pub fn kernel_bytes_bound(senders_of: &[Side], samples: &[EyeSample], w: f64) -> u128 {
    const ENTRY: u128 = 40;
    let pixels = samples_by_pixel(samples);
    senders_of
        .par_iter()
        .map(|si| {
            if si.albedo <= 0.0 {
                return 0;
            }
            let extent = 4.0 * si.radius();
            pixels
                .iter()
                .map(|(_, members)| {
                    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                    for &k in members {
                        let s = &samples[k];
                        if si.normal.dot(s.point - si.center) <= 0.0 {
                            continue;
                        }
                        let [c0, c1, c2, c3] = s.corner_points;
                        let footprint = (c3 - c0).length().max((c2 - c1).length());
                        let d = s.distance_m + (si.center - s.point).length();
                        lo = lo.min(d - extent - footprint);
                        hi = hi.max(d + extent + footprint);
                    }
                    if lo > hi {
                        0
                    } else {
                        ENTRY + 8 * (((hi - lo) / w).ceil() as u128 + 3)
                    }
                })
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

/// Senders per work item of `gather`: enough to amortise a histogram per item, few enough that
/// a one-pixel eye still spreads over every core.
const SENDERS_PER_ITEM: usize = 64;

/// Add what the pixels see of `radiosity` (per side, `grid_len` bins each; `active[i]` the bins
/// of side i that hold anything) to `layer` (per pixel, `grid_len` bins each).
pub fn gather(
    points: &[PixelGather],
    radiosity: &[f64],
    active: &[std::ops::Range<usize>],
    grid_len: usize,
    layer: &mut [f64],
) {
    let items: Vec<(usize, &[(u32, DelayKernel)])> = points
        .iter()
        .flat_map(|g| {
            g.senders
                .chunks(SENDERS_PER_ITEM)
                .map(move |c| (g.pixel, c))
        })
        .collect();
    for batch in items.chunks(64) {
        let results: Vec<Vec<f64>> = batch
            .par_iter()
            .map(|(_, senders)| {
                let mut out = vec![0.0; grid_len];
                for (i, kernel) in senders.iter() {
                    let i = *i as usize;
                    let source = &radiosity[i * grid_len..(i + 1) * grid_len];
                    kernel.apply(source, active[i].clone(), 1.0, &mut out);
                }
                out
            })
            .collect();
        for ((pixel, _), out) in batch.iter().zip(results) {
            let target = &mut layer[pixel * grid_len..(pixel + 1) * grid_len];
            target.iter_mut().zip(out).for_each(|(t, v)| *t += v);
        }
    }
}
