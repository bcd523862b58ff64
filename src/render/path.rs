//! The time-resolved Monte Carlo path tracer: paths from the eye, next-event estimation to every
//! light, each contribution binned at its exact arrival time and filed under its bounce count.

use super::eye::eye_direction;
use super::path_sampler::PathSampler;
use super::pixel_sums::{Finish, ItemResult, OpenPixel};
use super::sampling::cosine_hemisphere;
use super::{RenderSettings, RenderStats};
use crate::geometry::surface_offset;
use crate::geometry::{Frame, Ray, Vec3};
use crate::scene::{Light, Material, Scene};
use crate::tprf::Tprf;
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;

/// Samples of one pixel handled as one work item. Fixed, so results do not depend on threads;
/// a multiple of every batch size (path_sampler::MAX_BATCH), so batches never straddle items.
const SAMPLES_PER_ITEM: u64 = 4096;
/// Bounces before Russian roulette may end a path; early bounces carry most energy.
const ROULETTE_AFTER: usize = 3;
/// Memory the in-flight work items may use for their accumulators.
const BATCH_MEMORY_BYTES: usize = 256 << 20;

/// One pixel's sample range.
#[derive(Debug, Clone, Copy)]
struct Item {
    pixel: usize,
    first_sample: u64,
    samples: u64,
}

/// Sums over one item's samples: per (layer, bin) the value and its square, per bin the same for
/// the total, and the counters.
struct ItemSums {
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
    total: Vec<f64>,
    total_sq: Vec<f64>,
    /// Sum over samples of (the sample's whole contribution to the window) and its square.
    window: f64,
    window_sq: f64,
    /// Bins `touched_lo..touched_hi` hold every nonzero sum: the reduction visits only those.
    touched_lo: usize,
    touched_hi: usize,
    stats: RenderStats,
    cut_past_window: u64,
    at_depth_cap: u64,
    depth_cap_throughput: f64,
    /// The batch being traced: its values per (layer, bin), summed over its samples before
    /// they are squared (the batch is the variance's unit).
    batch: BatchSums,
}

/// One batch's contributions, dense, with the bins it touched listed so that folding it into
/// the item's sums visits only those.
struct BatchSums {
    values: Vec<f64>,
    marked: Vec<bool>,
    bins: Vec<u32>,
    window: f64,
}

/// One contribution of a sample before it is merged: bin, layer, value.
type Contribution = (u32, u32, f64);

pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> (Tprf, RenderStats) {
    let eye = &scene.eye;
    let axis = eye.axis;
    let layers = settings.max_bounces + 2;
    let pixels = eye.layout.count();
    let mut tprf = Tprf::zeros(
        axis,
        eye.layout,
        eye.response.quantity(),
        settings.max_bounces,
    );
    tprf.samples_per_pixel = settings.samples;
    let batch_size = settings.sampler.batch_size(settings.samples);
    tprf.sampling = Some(crate::tprf::Sampling {
        sampler: settings.sampler.name(),
        batch: batch_size,
    });

    // Items are made batch by batch from their index, so a huge sample count costs time, not an
    // item list of that size up front.
    let items_per_pixel = settings.samples.div_ceil(SAMPLES_PER_ITEM);
    let (first_pixel, end_pixel) = settings.pixel_range.map_or((0, pixels), |(a, b)| {
        (a.min(pixels), b.min(pixels).max(a.min(pixels)))
    });
    let item_count = ((end_pixel - first_pixel) as u64).saturating_mul(items_per_pixel);
    let item_at = |index: u64| {
        let (pixel, k) = (
            first_pixel + (index / items_per_pixel) as usize,
            index % items_per_pixel,
        );
        let first_sample = k * SAMPLES_PER_ITEM;
        Item {
            pixel,
            first_sample,
            samples: SAMPLES_PER_ITEM.min(settings.samples - first_sample),
        }
    };
    let item_bytes = (2 * layers + 2) * axis.count * 8;
    let batch = (BATCH_MEMORY_BYTES / item_bytes.max(1))
        .clamp(1, 1024)
        .max(2 * rayon::current_num_threads());

    let tracer = Tracer::new(scene, settings);
    let mut stats = RenderStats::default();
    let bins = axis.count;
    let finish = Finish {
        samples: settings.samples,
        batch: batch_size,
    };
    let mut open = OpenPixel::new(layers, bins);
    let mut next_item = 0u64;
    while next_item < item_count {
        let end = next_item.saturating_add(batch as u64).min(item_count);
        let chunk: Vec<Item> = (next_item..end).map(item_at).collect();
        next_item = end;
        let results: Vec<ItemResult> = chunk
            .par_iter()
            .map_init(
                || tracer.scratch(layers),
                |scratch, item| {
                    let result = tracer.run_item(item, layers, scratch);
                    // Reported as each item ends, not batch by batch after the reduction: a
                    // progress bar fed a whole batch at once after a long wait (the first batch
                    // also waits for the set-up) took its rate from one item per batch and
                    // estimated hours for seconds.
                    progress(item.samples);
                    result
                },
            )
            .collect();
        // Reduce in item order: the sums are the same bits whatever ran where. A pixel's items
        // are consecutive, so it is finished (means and errors) as soon as its last one is in.
        for (item, r) in chunk.iter().zip(results) {
            open.add(&mut tprf, item.pixel, &r);
            if item.first_sample + item.samples == settings.samples {
                open.finish(&mut tprf, item.pixel, finish);
            }
            stats.add(&r.stats);
            tprf.left_out.paths_cut_past_window += r.cut_past_window;
            tprf.left_out.paths_at_depth_cap += r.at_depth_cap;
            tprf.left_out.depth_cap_throughput += r.depth_cap_throughput;
        }
    }
    let n = settings.samples as f64;
    tprf.left_out.depth_cap_throughput /= n;
    let caustics_missed = misses_caustics(scene);
    tprf.left_out.energy_bound =
        (tprf.left_out.paths_at_depth_cap == 0 && !caustics_missed).then_some(0.0);
    tprf.left_out.note = if caustics_missed {
        "left out, unbounded: light from a point light or laser reflected by a mirror onto a scattering surface (a caustic), \
         which tracing from the eye cannot find; everything else inside the window is estimated without bias"
            .to_string()
    } else if tprf.left_out.paths_at_depth_cap == 0 {
        "nothing inside the window was left out: the estimate is unbiased, its error is statistical (see the variance); \
         paths cut past the window end could not have arrived inside it"
            .to_string()
    } else {
        format!(
            "{} paths reached the depth cap of {} bounces and were stopped; what they would still have added is not estimated",
            tprf.left_out.paths_at_depth_cap, settings.max_depth
        )
    };
    (tprf, stats)
}

/// A mirror and a point light or laser: light -> mirror -> diffuse -> eye has probability zero
/// of being sampled from the eye, so the estimate misses it.
fn misses_caustics(scene: &Scene) -> bool {
    let mirrors = scene.primitives.iter().any(|p| {
        matches!(
            scene.materials[p.material as usize],
            Material::Mirror { .. }
        )
    });
    mirrors
        && scene
            .lights
            .iter()
            .any(|l| !matches!(l, Light::Area { .. }))
}

struct Tracer<'a> {
    scene: &'a Scene,
    settings: &'a RenderSettings,
    /// A path longer than this cannot arrive before the window ends, whatever its light's delay.
    budget_m: f64,
}

impl<'a> Tracer<'a> {
    fn new(scene: &'a Scene, settings: &'a RenderSettings) -> Self {
        Tracer {
            scene,
            settings,
            budget_m: scene.eye.axis.end_m() - scene.earliest_emission_m(),
        }
    }

    /// Dense sums for one item, reused from item to item on the same thread.
    fn scratch(&self, layers: usize) -> ItemSums {
        let bins = self.scene.eye.axis.count;
        ItemSums {
            sum: vec![0.0; layers * bins],
            sum_sq: vec![0.0; layers * bins],
            total: vec![0.0; bins],
            total_sq: vec![0.0; bins],
            window: 0.0,
            window_sq: 0.0,
            touched_lo: bins,
            touched_hi: 0,
            stats: RenderStats::default(),
            cut_past_window: 0,
            at_depth_cap: 0,
            depth_cap_throughput: 0.0,
            batch: BatchSums {
                values: vec![0.0; layers * bins],
                marked: vec![false; bins],
                bins: Vec::new(),
                window: 0.0,
            },
        }
    }

    /// Trace one item's samples into `sums` (all zero on entry, and left all zero on return) and
    /// hand back only the bins it touched.
    fn run_item(&self, item: &Item, layers: usize, sums: &mut ItemSums) -> ItemResult {
        let bins = self.scene.eye.axis.count;
        let settings = self.settings;
        let batch = settings.sampler.batch_size(settings.samples);
        let mut buffer: Vec<Contribution> = Vec::with_capacity(64);
        // Items start at multiples of SAMPLES_PER_ITEM and batches divide both it and the
        // sample count, so every batch lies inside one item.
        let end = item.first_sample + item.samples;
        let mut first = item.first_sample;
        while first < end {
            let keys = settings
                .sampler
                .batch_keys(settings.seed, item.pixel, first / batch, batch);
            for s in first..first + batch {
                buffer.clear();
                let mut sampler = PathSampler::new(
                    settings.seed,
                    item.pixel,
                    s,
                    keys.as_ref().map(|k| (k, (s - first) as u32)),
                );
                self.trace(item.pixel, &mut sampler, &mut buffer, sums);
                add_to_batch(&buffer, sums);
            }
            // The batch is the variance's unit: its whole contribution to each bin is squared.
            fold_batch(sums, bins, layers);
            first += batch;
        }
        let lo = sums.touched_lo.min(sums.touched_hi);
        let hi = sums.touched_hi;
        let width = hi - lo;
        let mut result = ItemResult {
            lo,
            width,
            sum: Vec::with_capacity(layers * width),
            sum_sq: Vec::with_capacity(layers * width),
            total: sums.total[lo..hi].to_vec(),
            total_sq: sums.total_sq[lo..hi].to_vec(),
            window: sums.window,
            window_sq: sums.window_sq,
            stats: sums.stats,
            cut_past_window: sums.cut_past_window,
            at_depth_cap: sums.at_depth_cap,
            depth_cap_throughput: sums.depth_cap_throughput,
        };
        for layer in 0..layers {
            let range = layer * bins + lo..layer * bins + hi;
            result.sum.extend_from_slice(&sums.sum[range.clone()]);
            result.sum_sq.extend_from_slice(&sums.sum_sq[range.clone()]);
            sums.sum[range.clone()].fill(0.0);
            sums.sum_sq[range].fill(0.0);
        }
        sums.total[lo..hi].fill(0.0);
        sums.total_sq[lo..hi].fill(0.0);
        sums.window = 0.0;
        sums.window_sq = 0.0;
        sums.touched_lo = bins;
        sums.touched_hi = 0;
        sums.stats = RenderStats::default();
        sums.cut_past_window = 0;
        sums.at_depth_cap = 0;
        sums.depth_cap_throughput = 0.0;
        result
    }

    /// Follow one path from the eye, pushing every contribution it makes into `out`.
    fn trace(
        &self,
        pixel: usize,
        rng: &mut PathSampler,
        out: &mut Vec<Contribution>,
        sums: &mut ItemSums,
    ) {
        let scene = self.scene;
        let eye = &scene.eye;
        let max_layer = (self.settings.max_bounces + 1) as u32;
        let (u1, u2) = rng.pair();
        let start = eye_direction(eye, &eye.regions[pixel], u1, u2);
        let mut ray = Ray::new(eye.position, start.direction);
        let mut throughput = start.weight;
        let initial_throughput = start.weight;
        let mut path_m = 0.0f64;
        // Path length is measured between true vertices, not from the offset ray origins, so
        // arrival times carry no offset error.
        let mut vertex = eye.position;
        let mut bounces = 0usize;
        // Solid-angle pdf of the last scattering direction, for MIS on emitter hits;
        // `None` after the eye or a mirror, where light sampling could not have found the emitter.
        let mut last_pdf: Option<f64> = None;
        sums.stats.paths += 1;
        loop {
            sums.stats.rays += 1;
            let Some(hit) = scene.closest_hit(&ray, f64::INFINITY) else {
                break;
            };
            let point = ray.at(hit.t);
            path_m += (point - vertex).length();
            vertex = point;
            if path_m > self.budget_m {
                sums.cut_past_window += 1;
                break;
            }
            let primitive = &scene.primitives[hit.primitive as usize];
            let facing = if hit.normal.dot(ray.direction) < 0.0 {
                hit.normal
            } else {
                -hit.normal
            };

            if let Some(light_index) = primitive.emitter {
                let light = &scene.lights[light_index as usize];
                if let Light::Area {
                    radiance,
                    area_m2,
                    normal,
                    emission,
                    ..
                } = *light
                {
                    let cos_light = -normal.dot(ray.direction);
                    if cos_light > 0.0 {
                        let mis = match last_pdf {
                            None => 1.0,
                            Some(pdf_bsdf) => {
                                let pdf_light = hit.t * hit.t / (area_m2 * cos_light);
                                power_heuristic(pdf_bsdf, pdf_light)
                            }
                        };
                        let layer = (bounces as u32).min(max_layer);
                        emission.spread(
                            &eye.axis,
                            path_m,
                            throughput * radiance * mis,
                            |bin, v| out.push((bin as u32, layer, v)),
                        );
                    }
                }
            }

            if bounces >= self.settings.max_depth {
                sums.at_depth_cap += 1;
                sums.depth_cap_throughput += throughput;
                break;
            }
            match scene.materials[primitive.material as usize] {
                Material::Absorber | Material::Virtual => break,
                Material::Mirror { reflectance } => {
                    throughput *= reflectance;
                    let d = ray.direction;
                    let reflected = d - 2.0 * d.dot(hit.normal) * hit.normal;
                    ray = Ray::new(point + facing * surface_offset(point), reflected);
                    last_pdf = None;
                }
                Material::Lambertian { albedo } => {
                    let origin = point + facing * surface_offset(point);
                    let layer = ((bounces + 1) as u32).min(max_layer);
                    for light in &scene.lights {
                        let scale = throughput * albedo * FRAC_1_PI;
                        self.next_event(
                            light,
                            point,
                            origin,
                            facing,
                            path_m,
                            scale,
                            layer,
                            rng,
                            out,
                            &mut sums.stats,
                        );
                    }
                    let (u1, u2) = rng.pair();
                    let local = cosine_hemisphere(u1, u2);
                    let direction = Frame::around(facing).to_world(local);
                    throughput *= albedo;
                    last_pdf = Some(local.z * FRAC_1_PI);
                    ray = Ray::new(origin, direction);
                }
            }
            bounces += 1;
            if throughput <= 0.0 {
                break;
            }
            if bounces >= ROULETTE_AFTER {
                let keep = (throughput / initial_throughput).min(1.0);
                if rng.next_f64() >= keep {
                    break;
                }
                throughput /= keep;
            }
        }
    }

    /// Light arriving at `point` straight from `light`, scattered towards the path: `scale` is the
    /// path throughput times the BRDF. Shadow rays start at `origin`, `point` pushed off the surface.
    #[allow(clippy::too_many_arguments)]
    fn next_event(
        &self,
        light: &Light,
        point: Vec3,
        origin: Vec3,
        normal: Vec3,
        path_m: f64,
        scale: f64,
        layer: u32,
        rng: &mut PathSampler,
        out: &mut Vec<Contribution>,
        stats: &mut RenderStats,
    ) {
        let axis = &self.scene.eye.axis;
        let (target, intensity, emission, area_term) = match *light {
            Light::Point {
                position,
                intensity_j_per_sr,
                emission,
            } => (position, intensity_j_per_sr, emission, None),
            Light::Laser {
                position,
                direction,
                cos_divergence,
                intensity_j_per_sr,
                emission,
            } => {
                let to_point = (point - position).normalize();
                if to_point.dot(direction) < cos_divergence {
                    return;
                }
                (position, intensity_j_per_sr, emission, None)
            }
            Light::Area {
                corner,
                u,
                v,
                normal: light_normal,
                area_m2,
                radiance,
                emission,
                ..
            } => {
                let (a, b) = rng.pair();
                let y = corner + u * a + v * b;
                (y, radiance, emission, Some((light_normal, area_m2)))
            }
        };
        let to = target - point;
        let dist2 = to.length_squared();
        let dist = dist2.sqrt();
        let w = to / dist;
        let shadow_to = target - origin;
        let shadow_dist = shadow_to.length();
        let cos_here = normal.dot(w);
        if !(cos_here > 0.0) || path_m + dist > self.budget_m {
            return;
        }
        let mut value = scale * cos_here * intensity / dist2;
        if let Some((light_normal, area_m2)) = area_term {
            let cos_light = -light_normal.dot(w);
            if !(cos_light > 0.0) {
                return;
            }
            // Uniform area sampling: radiance x cos_light x area / r^2, weighted against the
            // chance that BSDF sampling would have found the same point.
            let pdf_light = dist2 / (area_m2 * cos_light);
            value *= cos_light * area_m2 * power_heuristic(pdf_light, cos_here * FRAC_1_PI);
        }
        stats.shadow_rays += 1;
        // Stop short of the target so the light's own surface does not shadow it.
        if self.scene.occluded(
            &Ray::new(origin, shadow_to / shadow_dist),
            shadow_dist * (1.0 - 1e-9),
        ) {
            return;
        }
        emission.spread(axis, path_m + dist, value, |bin, v| {
            out.push((bin as u32, layer, v))
        });
    }
}

/// Veach's power heuristic (beta = 2) for the strategy with pdf `a` against one with pdf `b`.
#[inline]
fn power_heuristic(a: f64, b: f64) -> f64 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

/// Add one sample's contributions to its batch: per (layer, bin), in the order the path made
/// them, and the sample's whole contribution to the window.
fn add_to_batch(buffer: &[Contribution], sums: &mut ItemSums) {
    if buffer.is_empty() {
        return;
    }
    let batch = &mut sums.batch;
    let bins = batch.marked.len();
    let sample_total: f64 = buffer.iter().map(|c| c.2).sum();
    batch.window += sample_total;
    for &(bin, layer, v) in buffer {
        batch.values[layer as usize * bins + bin as usize] += v;
        if !std::mem::replace(&mut batch.marked[bin as usize], true) {
            batch.bins.push(bin);
        }
    }
}

/// Fold the batch into the item's sums: each (layer, bin) value and its square, each bin's
/// total over the layers (in layer order) and its square, the window's; then clear the batch.
/// With one sample per batch these are the sample's own values and squares, summed as the
/// plain per-sample variance needs.
fn fold_batch(sums: &mut ItemSums, bins: usize, layers: usize) {
    let batch = &mut sums.batch;
    for &bin in &batch.bins {
        let bin = bin as usize;
        batch.marked[bin] = false;
        sums.touched_lo = sums.touched_lo.min(bin);
        sums.touched_hi = sums.touched_hi.max(bin + 1);
        let mut bin_total = 0.0;
        for layer in 0..layers {
            let k = layer * bins + bin;
            let v = std::mem::take(&mut batch.values[k]);
            if v != 0.0 {
                sums.sum[k] += v;
                sums.sum_sq[k] += v * v;
                bin_total += v;
            }
        }
        sums.total[bin] += bin_total;
        sums.total_sq[bin] += bin_total * bin_total;
    }
    batch.bins.clear();
    let w = std::mem::take(&mut batch.window);
    sums.window += w;
    sums.window_sq += w * w;
}
