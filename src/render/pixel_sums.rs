//! A pixel's sums while its work items are reduced in order, and the step that turns them into
//! the pixel's means and f32 standard errors as soon as its last item is in.
//!
//! Why per pixel: the sums of squares must be f64 while they accumulate (a batch's square added
//! to millions of others), but the result keeps standard errors in f32. Holding the squares for
//! the one pixel being reduced, rather than for the whole image, keeps a large render's memory
//! near the size of its output.

use super::RenderStats;
use crate::tprf::{Tprf, std_error_f32};

/// What one work item adds to its pixel: its sums over the bins `lo..lo + width` it touched
/// (layer-major), so results waiting for the ordered reduction stay small.
pub(super) struct ItemResult {
    pub lo: usize,
    pub width: usize,
    pub sum: Vec<f64>,
    pub sum_sq: Vec<f64>,
    pub total: Vec<f64>,
    pub total_sq: Vec<f64>,
    pub window: f64,
    pub window_sq: f64,
    pub stats: RenderStats,
    pub cut_past_window: u64,
    pub at_depth_cap: u64,
    pub depth_cap_throughput: f64,
}

/// How a pixel's sums become a mean and the variance of that mean: `samples` in all, in batches
/// of `batch` (the variance's unit is the batch, see path_sampler).
#[derive(Clone, Copy)]
pub(super) struct Finish {
    pub samples: u64,
    pub batch: u64,
}

impl Finish {
    /// The mean of `sum` over the samples and the variance of that mean from the spread of the
    /// batch means (`sum_sq` sums each batch's sum squared). With batches of one sample this is
    /// the plain sample variance over the samples, to the bit.
    pub fn mean_and_variance(self, sum: f64, sum_sq: f64) -> (f64, f64) {
        let n = self.samples as f64;
        let b = self.batch as f64;
        let batches = n / b;
        let mean = sum / n;
        let variance = if batches > 1.0 {
            ((sum_sq / (b * n) - mean * mean) * batches / (batches - 1.0)).max(0.0) / batches
        } else {
            0.0
        };
        (mean, variance)
    }
}

/// The pixel whose items are being reduced: the values go straight into the result (as sums until
/// the pixel is finished), the squares wait here in f64.
pub(super) struct OpenPixel {
    layers: usize,
    bins: usize,
    sum_sq: Vec<f64>,
    total_sq: Vec<f64>,
    window: f64,
    window_sq: f64,
    /// Bins `lo..hi` hold every nonzero sum of the open pixel.
    lo: usize,
    hi: usize,
}

impl OpenPixel {
    pub fn new(layers: usize, bins: usize) -> Self {
        OpenPixel {
            layers,
            bins,
            sum_sq: vec![0.0; layers * bins],
            total_sq: vec![0.0; bins],
            window: 0.0,
            window_sq: 0.0,
            lo: bins,
            hi: 0,
        }
    }

    /// Add one item of `pixel` (the items of a pixel come one after another, in sample order).
    pub fn add(&mut self, tprf: &mut Tprf, pixel: usize, r: &ItemResult) {
        let (bins, w) = (self.bins, r.width);
        let base = pixel * bins + r.lo;
        for layer in 0..self.layers {
            let dst = &mut tprf.layers[layer][base..base + w];
            let dst_sq = &mut self.sum_sq[layer * bins + r.lo..layer * bins + r.lo + w];
            for b in 0..w {
                dst[b] += r.sum[layer * w + b];
                dst_sq[b] += r.sum_sq[layer * w + b];
            }
        }
        let total = &mut tprf.total[base..base + w];
        let total_sq = &mut self.total_sq[r.lo..r.lo + w];
        for b in 0..w {
            total[b] += r.total[b];
            total_sq[b] += r.total_sq[b];
        }
        self.window += r.window;
        self.window_sq += r.window_sq;
        if w > 0 {
            self.lo = self.lo.min(r.lo);
            self.hi = self.hi.max(r.lo + w);
        }
    }

    /// The pixel's last item is in: turn its sums into means and standard errors, and clear the
    /// squares for the next pixel.
    pub fn finish(&mut self, tprf: &mut Tprf, pixel: usize, how: Finish) {
        let bins = self.bins;
        let (lo, hi) = (self.lo.min(self.hi), self.hi);
        let base = pixel * bins;
        for layer in 0..self.layers {
            let values = &mut tprf.layers[layer][base + lo..base + hi];
            let errors = &mut tprf.layer_error[layer][base + lo..base + hi];
            let squares = &mut self.sum_sq[layer * bins + lo..layer * bins + hi];
            for ((v, e), q) in values.iter_mut().zip(errors).zip(squares.iter_mut()) {
                // Most bins of the deeper layers saw nothing: their mean and error stay zero.
                if *v == 0.0 && *q == 0.0 {
                    continue;
                }
                let (mean, variance) = how.mean_and_variance(*v, *q);
                *v = mean;
                *e = std_error_f32(variance.sqrt());
                *q = 0.0;
            }
        }
        let values = &mut tprf.total[base + lo..base + hi];
        let errors = &mut tprf.total_error[base + lo..base + hi];
        for ((v, e), q) in values
            .iter_mut()
            .zip(errors)
            .zip(self.total_sq[lo..hi].iter_mut())
        {
            let (mean, variance) = how.mean_and_variance(*v, *q);
            *v = mean;
            *e = std_error_f32(variance.sqrt());
            *q = 0.0;
        }
        let (_, window_variance) = how.mean_and_variance(self.window, self.window_sq);
        tprf.pixel_sum_variance[pixel] = window_variance;
        self.window = 0.0;
        self.window_sq = 0.0;
        self.lo = bins;
        self.hi = 0;
    }
}
