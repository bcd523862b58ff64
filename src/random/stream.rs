//! A counter-based random stream keyed by (seed, work item, sample index).
//!
//! The key is hashed from the three numbers and the stream is SplitMix64 from that key, so every
//! sample's numbers depend only on its own identity: results do not depend on thread count, on
//! scheduling, or on how samples are split into chunks.

/// SplitMix64's output function (Steele, Lea and Flood 2014): a bijective 64-bit mixer.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

const GOLDEN_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

#[derive(Debug, Clone)]
pub struct SampleRng {
    state: u64,
}

impl SampleRng {
    pub fn new(seed: u64, item: u64, sample: u64) -> Self {
        // Each mix separates the fields, so (seed, item, sample) triples that differ anywhere give
        // unrelated keys (a plain xor would collide on (a, b) vs (b, a)).
        let key = mix64(
            mix64(mix64(seed ^ 0x7470_7266_5f72_6e67).wrapping_add(item)).wrapping_add(sample),
        );
        SampleRng { state: key }
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        mix64(self.state)
    }

    /// Uniform in [0, 1), 53 bits.
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(SampleRng::new(1, 2, 3), |r, _: i32| Some(r.next_u64()))
            .collect();
        let b: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(SampleRng::new(1, 2, 3), |r, _: i32| Some(r.next_u64()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(
            SampleRng::new(1, 2, 3).next_u64(),
            SampleRng::new(1, 3, 2).next_u64()
        );
        assert_ne!(
            SampleRng::new(0, 0, 0).next_u64(),
            SampleRng::new(0, 0, 1).next_u64()
        );
    }

    /// Mean and variance of uniform [0, 1) are 1/2 and 1/12: check both with z scores.
    #[test]
    fn uniform_floats_have_the_right_moments() {
        let n = 200_000;
        let mut sum = 0.0;
        let mut sum_sq = 0.0;
        for s in 0..n {
            let x = SampleRng::new(7, 0, s).next_f64();
            assert!((0.0..1.0).contains(&x));
            sum += x;
            sum_sq += x * x;
        }
        let mean = sum / n as f64;
        let z_mean = (mean - 0.5) / (1.0f64 / 12.0 / n as f64).sqrt();
        // Var(x^2) for uniform = 1/5 - 1/9.
        let z_sq = (sum_sq / n as f64 - 1.0 / 3.0) / ((1.0 / 5.0 - 1.0 / 9.0) / n as f64).sqrt();
        assert!(
            z_mean.abs() < 5.0 && z_sq.abs() < 5.0,
            "z = {z_mean}, {z_sq}"
        );
    }
}
