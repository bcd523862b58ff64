//! Where a path's random numbers come from. With the stratified sampler (the default) a pixel's
//! samples go in batches of a power of two; inside a batch, the first few pairs of numbers a
//! path draws (the eye's direction, then at each of its first bounces the point on an area light
//! and the scattering direction) are points of shuffled, Owen-scrambled Sobol sequences of the
//! batch's own (so the batch's eye directions cover the pixel evenly, and so on): the first two
//! pairs jointly, as one four-dimensional point (the eye's direction with the first light point
//! or scattering direction: together they place a path's first two vertices), each later pair
//! on its own; the rest come from the counter-based stream. Batches are independent randomisations, so the spread of their
//! means is an honest estimate of the error, which the path tracer reports: the batch is the
//! unit of its variance. The independent sampler draws every number from the stream, one sample
//! per batch.

use crate::random::SampleRng;
use crate::random::sobol::{Sequence, Sequence4};

/// How a path tracer draws its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sampler {
    /// Stratified: randomised Sobol pairs within batches (see the module).
    #[default]
    Sobol,
    /// Every number independent: plain Monte Carlo.
    Independent,
}

impl Sampler {
    pub fn name(self) -> &'static str {
        match self {
            Sampler::Sobol => "sobol",
            Sampler::Independent => "independent",
        }
    }

    /// Samples per batch for `samples` per pixel: the largest power of two up to
    /// [`MAX_BATCH`] that divides `samples` and leaves at least [`MIN_BATCHES`] batches (so
    /// the variance has enough of them), else 1; always 1 for the independent sampler.
    pub fn batch_size(self, samples: u64) -> u64 {
        if self == Sampler::Independent {
            return 1;
        }
        let mut b = MAX_BATCH;
        while b > 1 && (samples % b != 0 || samples / b < MIN_BATCHES) {
            b /= 2;
        }
        b
    }

    /// The sequences of batch `batch_index` of pixel `pixel` (`None` when nothing is
    /// stratified: the independent sampler, or batches of one).
    pub fn batch_keys(
        self,
        seed: u64,
        pixel: usize,
        batch_index: u64,
        batch: u64,
    ) -> Option<BatchKeys> {
        (self == Sampler::Sobol && batch > 1).then(|| {
            // One key per (seed, pixel, batch): every pair's sequence derives from it.
            let key =
                SampleRng::new(seed ^ 0x736f_626f_6c5f_6b65, pixel as u64, batch_index).next_u64();
            BatchKeys {
                joint: Sequence4::new(key),
                sequences: std::array::from_fn(|p| {
                    let p = p as u64 + 1;
                    Sequence::new(key ^ (p << 56) ^ p)
                }),
                mask: (batch - 1) as u32,
            }
        })
    }
}

/// The most samples one batch stratifies. Larger batches stratify better (the error of a
/// batch's mean over a pixel's smooth parts falls faster than one over its samples), so a
/// pixel with many samples gets large ones, as long as [`MIN_BATCHES`] are left. Not past
/// 4096: with batches of 65 536, one bin of scenes/plane.json (its farthest, a sliver of the
/// pixel) had batch means agreeing to 2e-7 while all erring alike by 2e-4 (stated error 10^4
/// too small; tests/physics.rs caught it): the hashed scrambles seem not to randomise the
/// finest digits enough there. Not understood yet.
pub const MAX_BATCH: u64 = 4096;
const _: () = assert!(
    MAX_BATCH <= 4096,
    "path.rs's work items of 4096 samples hold whole batches"
);
/// The fewest batches a pixel's variance is estimated from, where its samples allow. Fewer
/// batches mean larger ones, which stratify better, against a stated variance with fewer
/// degrees of freedom: on the Cornell box at 1024 samples, 16 batches of 64 against 64 of 16
/// made the error 1.5x smaller in variance (bounce 0, the light seen directly, 2.8x; pair
/// errors of four seeds, measured by hand on 2026-12-25, no command here repeats it), but the
/// stated errors then follow a t distribution with 15 degrees of freedom, whose tails the
/// physics tests' z limits (set for near-Gaussian errors) do not allow for
/// (tests/tmf8820_calibration.rs saw |z| 4.74 over 514 bins). Kept at 64 until they do.
pub const MIN_BATCHES: u64 = 64;
/// Pairs a path draws from its batch's sequences: the eye, then two per bounce for the first
/// few bounces; later pairs come from the stream (by then a path's numbers matter less).
const STRATIFIED_PAIRS: u32 = 9;

/// The sequences of one batch, drawn once for all its samples: one four-dimensional for the
/// first two pairs, then one per stratified pair.
pub struct BatchKeys {
    joint: Sequence4,
    sequences: [Sequence; STRATIFIED_PAIRS as usize - 2],
    /// The batch's size less one (a power of two less one).
    mask: u32,
}

/// The numbers of one path: sample `sample` of pixel `pixel`.
pub struct PathSampler<'k> {
    rng: SampleRng,
    /// The batch's sequences and the sample's index in its batch.
    stratified: Option<(&'k BatchKeys, u32)>,
    pair: u32,
    /// The joint point's second pair, drawn with the first.
    second: (f64, f64),
}

impl<'k> PathSampler<'k> {
    pub fn new(
        seed: u64,
        pixel: usize,
        sample: u64,
        stratified: Option<(&'k BatchKeys, u32)>,
    ) -> Self {
        PathSampler {
            rng: SampleRng::new(seed, pixel as u64, sample),
            stratified,
            pair: 0,
            second: (0.0, 0.0),
        }
    }

    /// The next pair of numbers in [0, 1): stratified across the batch while the path is among
    /// its first [`STRATIFIED_PAIRS`] pairs, else from the stream.
    #[inline]
    pub fn pair(&mut self) -> (f64, f64) {
        match self.stratified {
            Some((keys, index)) if self.pair < STRATIFIED_PAIRS => {
                let p = self.pair as usize;
                self.pair += 1;
                match p {
                    0 => {
                        let [a, b, c, d] = keys.joint.point_in(index, keys.mask);
                        self.second = (c, d);
                        (a, b)
                    }
                    1 => self.second,
                    _ => keys.sequences[p - 2].point_in(index, keys.mask),
                }
            }
            _ => (self.rng.next_f64(), self.rng.next_f64()),
        }
    }

    /// One number from the stream (never stratified: Russian roulette's).
    pub fn next_f64(&mut self) -> f64 {
        self.rng.next_f64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_divide_the_samples_and_leave_enough_of_them() {
        let s = Sampler::Sobol;
        assert_eq!(s.batch_size(1_048_576), 4096);
        assert_eq!(s.batch_size(1 << 30), 4096);
        assert_eq!(s.batch_size(4096), 64);
        assert_eq!(s.batch_size(16_384), 256);
        assert_eq!(s.batch_size(1_000_000), 64);
        assert_eq!(s.batch_size(1000), 8);
        assert_eq!(s.batch_size(64), 1);
        assert_eq!(s.batch_size(1), 1);
        assert_eq!(Sampler::Independent.batch_size(1_048_576), 1);
        for n in 1..5000u64 {
            let b = s.batch_size(n);
            assert!(b.is_power_of_two() && n % b == 0 && (b == 1 || n / b >= MIN_BATCHES));
        }
    }

    #[test]
    fn the_eye_pairs_of_a_batch_stratify_the_square() {
        // 64 samples of one batch: their first pairs put one point in each cell of 8 x 8.
        let batch = 64;
        let mut seen = [false; 64];
        let keys = Sampler::Sobol.batch_keys(9, 3, 1, batch).unwrap();
        for s in 64..128u64 {
            let (u, v) = PathSampler::new(9, 3, s, Some((&keys, (s - 64) as u32))).pair();
            let cell = (u * 8.0) as usize * 8 + (v * 8.0) as usize;
            assert!(
                !std::mem::replace(&mut seen[cell], true),
                "two in cell {cell}"
            );
        }
    }

    #[test]
    fn the_independent_sampler_is_the_plain_stream() {
        assert!(Sampler::Independent.batch_keys(5, 2, 77, 1).is_none());
        let mut a = PathSampler::new(5, 2, 77, None);
        let mut rng = SampleRng::new(5, 2, 77);
        assert_eq!(a.pair(), (rng.next_f64(), rng.next_f64()));
        assert_eq!(a.next_f64(), rng.next_f64());
    }
}
