//! `Tprf`: per-pixel, per-bin, per-bounce energy with its standard error and the account of what was left out.

use super::TimeAxis;

/// What one bin of the eye measures; fixes the unit of every value in a [`Tprf`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Cosine-weighted irradiance on a surface facing the look direction, integrated over the bin.
    RadiantExposure,
    /// Irradiance on a small sphere (no cosine), integrated over the bin.
    Fluence,
    /// Radiance averaged over the pixel (film area for rectangles, solid angle for cones).
    Radiance,
}

impl Quantity {
    pub fn unit(&self) -> &'static str {
        match self {
            Quantity::RadiantExposure | Quantity::Fluence => "J m^-2",
            Quantity::Radiance => "J m^-2 sr^-1",
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Quantity::RadiantExposure => "radiant exposure (flat, cosine-weighted)",
            Quantity::Fluence => "fluence (isotropic)",
            Quantity::Radiance => "radiance (mean over pixel)",
        }
    }
}

/// How the eye's pixels are arranged: `width * height` of them, row-major, row 0 at the top.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelLayout {
    pub width: usize,
    pub height: usize,
    /// `"pixel"` for images and single fields of view, `"zone"` for zone sensors.
    pub kind: &'static str,
}

impl PixelLayout {
    pub fn count(&self) -> usize {
        self.width * self.height
    }
}

/// The account of what a render did not compute, so a user knows what the numbers omit.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LeftOut {
    /// Paths stopped because their length already exceeded the window end. They could not have
    /// contributed inside the window, so stopping them changes nothing in the result.
    pub paths_cut_past_window: u64,
    /// Paths stopped at the hard depth cap, with their summed throughput (importance still carried).
    pub paths_at_depth_cap: u64,
    pub depth_cap_throughput: f64,
    /// Upper bound on the energy missing from the window per bin sum (same unit as the values),
    /// when one can be stated; `None` when it cannot (see `note`).
    pub energy_bound: Option<f64>,
    /// One sentence on what the bound covers.
    pub note: String,
}

/// A transient photometric response: for each pixel and time bin, the energy the eye received in
/// that bin, split by the number of scattering events (bounce 0 = straight from an emitter).
///
/// Values are integrated over each bin (not densities), for the scene's lights as written: a light
/// of 1 J gives values per joule emitted. `layers[k]` holds bounce k for k = 0..=max_bounce, and
/// `layers[max_bounce + 1]` everything scattered more than `max_bounce` times.
/// Each layer is `pixels * bins`, pixel-major.
#[derive(Debug, Clone)]
pub struct Tprf {
    pub axis: TimeAxis,
    pub pixels: PixelLayout,
    pub quantity: Quantity,
    pub max_bounce: usize,
    pub layers: Vec<Vec<f64>>,
    /// Standard error of each layer's estimate (zero for a deterministic solver), in f32: see
    /// [`std_error_f32`] for why and what that keeps.
    pub layer_error: Vec<Vec<f32>>,
    /// Sum over layers, and the standard error of that sum (not from the layers' errors: layers
    /// of one path are correlated).
    pub total: Vec<f64>,
    pub total_error: Vec<f32>,
    /// Variance of each pixel's sum over the window (bins of one path are correlated, so this
    /// is not the sum of the bin variances). One value per pixel.
    pub pixel_sum_variance: Vec<f64>,
    pub samples_per_pixel: u64,
    /// How a Monte Carlo result drew its samples (`None` for a deterministic solver).
    pub sampling: Option<Sampling>,
    pub left_out: LeftOut,
}

/// A Monte Carlo result's sampler, and the samples per batch, the unit its variance is
/// estimated over (the spread of the batch means).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampling {
    pub sampler: &'static str,
    pub batch: u64,
}

impl Tprf {
    /// An all-zero result with room for `max_bounce + 2` layers.
    pub fn zeros(
        axis: TimeAxis,
        pixels: PixelLayout,
        quantity: Quantity,
        max_bounce: usize,
    ) -> Self {
        let n = pixels.count() * axis.count;
        let pixel_count = pixels.count();
        let layer_count = max_bounce + 2;
        Tprf {
            axis,
            pixels,
            quantity,
            max_bounce,
            layers: vec![vec![0.0; n]; layer_count],
            layer_error: vec![vec![0.0; n]; layer_count],
            total: vec![0.0; n],
            total_error: vec![0.0; n],
            pixel_sum_variance: vec![0.0; pixel_count],
            samples_per_pixel: 0,
            sampling: None,
            left_out: LeftOut::default(),
        }
    }

    /// Bytes a result of this shape occupies (values in f64, standard errors in f32); the
    /// memory check in scene validation uses it.
    pub fn bytes_needed(bins: u128, pixels: u128, max_bounce: usize) -> u128 {
        let arrays = max_bounce as u128 + 3;
        bins.saturating_mul(pixels)
            .saturating_mul(arrays)
            .saturating_mul(8 + 4)
    }

    pub fn layer_count(&self) -> usize {
        self.layers.len()
    }

    /// Index of the "more than `max_bounce`" layer.
    pub fn beyond_layer(&self) -> usize {
        self.max_bounce + 1
    }

    /// The bins of one pixel in the total.
    pub fn pixel_total(&self, pixel: usize) -> &[f64] {
        let bins = self.axis.count;
        &self.total[pixel * bins..(pixel + 1) * bins]
    }

    /// The bins of one pixel in one layer.
    pub fn pixel_layer(&self, layer: usize, pixel: usize) -> &[f64] {
        let bins = self.axis.count;
        &self.layers[layer][pixel * bins..(pixel + 1) * bins]
    }

    /// Standard error of one total bin.
    pub fn total_std_error(&self, index: usize) -> f64 {
        f64::from(self.total_error[index])
    }

    /// Variance of one total bin.
    pub fn total_variance_at(&self, index: usize) -> f64 {
        self.total_std_error(index).powi(2)
    }

    /// Variance of one layer's bin.
    pub fn layer_variance_at(&self, layer: usize, index: usize) -> f64 {
        f64::from(self.layer_error[layer][index]).powi(2)
    }

    /// Every total bin's variance, in bin order.
    pub fn total_variances(&self) -> Vec<f64> {
        self.total_error
            .iter()
            .map(|&e| f64::from(e).powi(2))
            .collect()
    }

    /// Every bin's variance in one layer, in bin order.
    pub fn layer_variances(&self, layer: usize) -> Vec<f64> {
        self.layer_error[layer]
            .iter()
            .map(|&e| f64::from(e).powi(2))
            .collect()
    }

    /// Sum of one layer's bin variances.
    pub fn layer_variance_sum(&self, layer: usize) -> f64 {
        self.layer_error[layer]
            .iter()
            .map(|&e| f64::from(e).powi(2))
            .sum()
    }

    /// Sum of all bins of all pixels in one layer.
    pub fn layer_sum(&self, layer: usize) -> f64 {
        self.layers[layer].iter().sum()
    }

    /// Sum of all bins of all pixels.
    pub fn total_sum(&self) -> f64 {
        self.total.iter().sum()
    }

    /// Variance of `total_sum`: pixels are sampled independently, so their sum variances add.
    pub fn total_sum_variance(&self) -> f64 {
        self.pixel_sum_variance.iter().sum()
    }

    /// Time of the peak of one pixel's total, at the centre of the peak bin, seconds.
    pub fn peak_time_s(&self, pixel: usize) -> Option<f64> {
        let bins = self.pixel_total(pixel);
        let (index, value) =
            bins.iter()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |best, (i, &v)| {
                    if v > best.1 { (i, v) } else { best }
                });
        if value > 0.0 {
            let (a, b) = self.axis.bin_edges_s(index);
            Some(0.5 * (a + b))
        } else {
            None
        }
    }
}

/// A standard error computed in f64 (from a variance: `variance.max(0).sqrt()`), as the result
/// stores it: in f32.
///
/// Why f32: a result holds a value and an error for every (layer, pixel, bin); errors in f64 made
/// a 256 x 256 x 1000-bin, 10-layer render need twice its output's size. An f32 keeps seven
/// digits, far finer than any error estimate is known (from 64 batch means its own relative error
/// is about 9%), and storing the standard error rather than the variance halves the exponent
/// range it needs. Errors above zero but below f32's smallest normal number (1.2e-38 in the
/// result's unit) are stored as that number, and errors past f32::MAX as f32::MAX: a nonzero
/// error never reads as zero and is never understated.
pub fn std_error_f32(e: f64) -> f32 {
    if e.is_nan() {
        return f32::NAN;
    }
    if e <= 0.0 {
        return 0.0;
    }
    if e >= f64::from(f32::MAX) {
        f32::MAX
    } else if e <= f64::from(f32::MIN_POSITIVE) {
        f32::MIN_POSITIVE
    } else {
        // Round up, so the stored error is never below the computed one.
        let rounded = e as f32;
        if f64::from(rounded) < e {
            rounded.next_up()
        } else {
            rounded
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stored_error_is_never_below_the_computed_one_and_never_zero_when_it_was_not() {
        for v in [
            1e-150, 1e-40, 1e-38, 1.6e-20, 1.0, 2.0, 1e-3, 1.8e35, 1e39, 1e150,
        ] {
            let e = std_error_f32(v);
            assert!(e > 0.0, "{v:e}: {e:e}");
            assert!(f64::from(e) >= v.min(f64::from(f32::MAX)), "{v:e}: {e:e}");
            if (1e-35..1e35).contains(&v) {
                let rel = f64::from(e) / v - 1.0;
                assert!(rel < 2.0 * f64::from(f32::EPSILON), "{v:e}: {rel:e}");
            }
        }
        assert_eq!(std_error_f32(0.0), 0.0);
        assert_eq!(std_error_f32(-1e-30), 0.0);
        assert!(std_error_f32(f64::NAN).is_nan());
    }

    #[test]
    fn a_fresh_result_has_the_requested_shape() {
        let axis = TimeAxis::from_path_m(0.0, 0.01, 10);
        let layout = PixelLayout {
            width: 3,
            height: 2,
            kind: "pixel",
        };
        let tprf = Tprf::zeros(axis, layout, Quantity::Radiance, 4);
        assert_eq!(tprf.layer_count(), 6);
        assert_eq!(tprf.beyond_layer(), 5);
        assert_eq!(tprf.total.len(), 60);
        assert_eq!(tprf.pixel_layer(5, 5).len(), 10);
        assert_eq!(Tprf::bytes_needed(10, 6, 4), 60 * 7 * 12);
        assert_eq!(Tprf::bytes_needed(u128::MAX, 2, 4), u128::MAX);
        assert_eq!(tprf.peak_time_s(0), None);
    }
}
