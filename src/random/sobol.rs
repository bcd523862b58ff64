//! Randomised two-dimensional Sobol points: the first two dimensions of Sobol's sequence, their
//! values Owen-scrambled and their order shuffled by hash-based nested scrambles (the method of
//! Burley, "Practical Hash-based Owen Scrambling", JCGT 2020). Any 2^m consecutive points of one
//! shuffled, scrambled sequence form a (0, m, 2)-net: every elementary box of area 2^-m of the
//! unit square holds exactly one of them, which is what stratifies a pixel's samples. Each
//! point is a pure function of its keys, so results stay the same bits for any thread count.

/// Direction numbers of one Sobol dimension as 32-bit fractions, v_k = m_k / 2^k, from its
/// primitive polynomial of degree `s` (inner coefficients `a`, the highest first, as the
/// Joe-Kuo tables give them) and initial odd numbers `m_1..m_s`, by Bratley and Fox's
/// recurrence m_k = 2 a_1 m_{k-1} xor 4 a_2 m_{k-2} xor ... xor 2^s m_{k-s} xor m_{k-s}.
const fn direction_numbers(s: usize, a: u32, initial: [u32; 3]) -> [u32; 32] {
    let mut m = [0u32; 33];
    let mut k = 1;
    while k <= 32 {
        m[k] = if k <= s {
            initial[k - 1]
        } else {
            let mut x = m[k - s] ^ (m[k - s] << s);
            let mut j = 1;
            while j < s {
                if (a >> (s - 1 - j)) & 1 == 1 {
                    x ^= m[k - j] << j;
                }
                j += 1;
            }
            x
        };
        k += 1;
    }
    let mut v = [0u32; 32];
    let mut k = 1;
    while k <= 32 {
        v[k - 1] = m[k] << (32 - k);
        k += 1;
    }
    v
}

/// Sobol's second to fourth dimensions (Joe and Kuo's new-joe-kuo-6.21201 rows d = 2, 3, 4:
/// s = 1, 2, 3; a = 0, 1, 1; m = (1), (1, 3), (1, 3, 1)). The second's generator matrix is
/// Pascal's triangle mod 2. With the first (the van der Corput sequence) they make a
/// (3, m, 4)-net of any aligned 2^m points: t is at most the sum of the degrees less one.
const SECOND_DIMENSION: [u32; 32] = direction_numbers(1, 0, [1, 0, 0]);
const THIRD_DIMENSION: [u32; 32] = direction_numbers(2, 1, [1, 3, 0]);
const FOURTH_DIMENSION: [u32; 32] = direction_numbers(3, 1, [1, 3, 1]);

/// A dimension's generator map with its values bit-reversed (the form the scrambles work in),
/// as four tables of 256, one per byte of the index: the map is linear over GF(2), so a value
/// is the xor of four lookups (a loop over the index's bits was a fifth of a pair's cost).
type ByteTables = [[u32; 256]; 4];

const fn byte_tables(direction: [u32; 32]) -> ByteTables {
    let mut t = [[0u32; 256]; 4];
    let mut byte = 0;
    while byte < 4 {
        let mut value = 0;
        while value < 256 {
            let mut y = 0;
            let mut bit = 0;
            while bit < 8 {
                if value & (1 << bit) != 0 {
                    y ^= direction[8 * byte + bit].reverse_bits();
                }
                bit += 1;
            }
            t[byte][value] = y;
            value += 1;
        }
        byte += 1;
    }
    t
}

static SECOND_TABLES: ByteTables = byte_tables(SECOND_DIMENSION);
static THIRD_TABLES: ByteTables = byte_tables(THIRD_DIMENSION);
static FOURTH_TABLES: ByteTables = byte_tables(FOURTH_DIMENSION);

/// Point `index` of one dimension, bit-reversed.
#[inline]
fn reversed_value(tables: &ByteTables, index: u32) -> u32 {
    tables[0][(index & 0xff) as usize]
        ^ tables[1][((index >> 8) & 0xff) as usize]
        ^ tables[2][((index >> 16) & 0xff) as usize]
        ^ tables[3][(index >> 24) as usize]
}

/// Point `index` of the unscrambled sequence, as 32-bit fractions of the unit square: the first
/// dimension is the van der Corput sequence (the index's bits reversed), the second Sobol's.
pub fn sobol_2d(index: u32) -> (u32, u32) {
    (
        index.reverse_bits(),
        reversed_value(&SECOND_TABLES, index).reverse_bits(),
    )
}

fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A nested (Owen) scramble of the bits of `x` from the most significant down, drawn by a key:
/// each bit is flipped or not as a function of the bits above it only. Done on the reversed
/// bits, where "above" becomes "below", with steps that each change a bit only through the bits
/// below it: adding a constant (carries move up), multiplying by an odd constant, and xoring in
/// the product with an even constant. Any such map is a nested scramble, so nets stay nets; the
/// key makes it random. On an index it shuffles the order of points instead: the first 2^m
/// indices go to one aligned block of 2^m, in a scrambled order.
#[derive(Debug, Clone, Copy)]
pub struct Scramble {
    a: u64,
    b: u64,
}

impl Scramble {
    pub fn new(key: u64) -> Scramble {
        let a = mix64(key);
        Scramble {
            a,
            b: mix64(a ^ 0x5bd1_e995_9d2c_5680),
        }
    }

    #[inline]
    pub fn apply(self, x: u32) -> u32 {
        self.apply_reversed(x.reverse_bits()).reverse_bits()
    }

    /// The scramble on bits already reversed, the result left reversed.
    #[inline]
    fn apply_reversed(self, mut v: u32) -> u32 {
        let (a, b) = (self.a, self.b);
        v = v.wrapping_add(a as u32);
        v = v.wrapping_mul((a >> 32) as u32 | 1);
        v ^= v.wrapping_mul(b as u32 & !1);
        v = v.wrapping_add((b >> 32) as u32);
        v ^= v.wrapping_mul(((a ^ b) >> 16) as u32 & !1);
        v.wrapping_mul((b >> 24) as u32 | 1)
    }
}

/// One randomised sequence: its shuffle and the scrambles of its two coordinates, drawn from
/// one key.
#[derive(Debug, Clone, Copy)]
pub struct Sequence {
    shuffle: Scramble,
    x: Scramble,
    y: Scramble,
}

impl Sequence {
    pub fn new(key: u64) -> Sequence {
        Sequence {
            shuffle: Scramble::new(key ^ 0x7368_7566),
            x: Scramble::new(key ^ 0x7363_7278),
            y: Scramble::new(key ^ 0x7363_7279),
        }
    }

    /// Point `index` of the sequence, in [0, 1)^2, for an index below `2^m` where `mask` is
    /// `2^m - 1`: the shuffle's image is kept in the first `2^m` points (the shuffle permutes
    /// the low `m` bits among themselves, whatever it does above them), so a batch of `2^m`
    /// samples draws every one of them once. The first `2^m` points are a net like any
    /// aligned block.
    #[inline]
    pub fn point_in(&self, index: u32, mask: u32) -> (f64, f64) {
        let i = self.shuffle.apply(index) & mask;
        // Both coordinates are scrambled in reversed form: the first dimension reversed is
        // the index itself.
        let x = self.x.apply_reversed(i).reverse_bits();
        let y = self
            .y
            .apply_reversed(reversed_value(&SECOND_TABLES, i))
            .reverse_bits();
        const SCALE: f64 = 1.0 / 4_294_967_296.0;
        (x as f64 * SCALE, y as f64 * SCALE)
    }
}

/// One randomised four-dimensional sequence: Sobol's first four dimensions under one shuffle,
/// each coordinate with its own scramble, for two pairs of numbers that a path draws one after
/// the other (the eye's direction and what its first bounce draws) and that together decide
/// where light goes: stratified jointly, not only each pair on its own.
#[derive(Debug, Clone, Copy)]
pub struct Sequence4 {
    shuffle: Scramble,
    coordinates: [Scramble; 4],
}

impl Sequence4 {
    pub fn new(key: u64) -> Sequence4 {
        Sequence4 {
            shuffle: Scramble::new(key ^ 0x7368_7566),
            coordinates: std::array::from_fn(|k| Scramble::new(key ^ (0x7363_7230 + k as u64))),
        }
    }

    /// Point `index` in [0, 1)^4, for an index below `2^m` where `mask` is `2^m - 1` (as
    /// [`Sequence::point_in`]).
    #[inline]
    pub fn point_in(&self, index: u32, mask: u32) -> [f64; 4] {
        let i = self.shuffle.apply(index) & mask;
        let reversed = [
            i,
            reversed_value(&SECOND_TABLES, i),
            reversed_value(&THIRD_TABLES, i),
            reversed_value(&FOURTH_TABLES, i),
        ];
        const SCALE: f64 = 1.0 / 4_294_967_296.0;
        std::array::from_fn(|k| {
            self.coordinates[k]
                .apply_reversed(reversed[k])
                .reverse_bits() as f64
                * SCALE
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every elementary box of area 2^-m (2^a columns by 2^(m - a) rows, for every a) holds
    /// exactly one of the `2^m` points.
    fn is_net(points: &[(u32, u32)], m: u32) -> bool {
        (0..=m).all(|a| {
            let mut seen = vec![false; 1 << m];
            points.iter().all(|&(x, y)| {
                let col = if a == 0 { 0 } else { x >> (32 - a) };
                let row = if a == m { 0 } else { y >> (32 - (m - a)) };
                let cell = ((col << (m - a)) | row) as usize;
                !std::mem::replace(&mut seen[cell], true)
            })
        })
    }

    fn scrambled(key: u64, first: u32, n: u32) -> Vec<(u32, u32)> {
        (first..first + n)
            .map(|i| {
                let (x, y) = sobol_2d(Scramble::new(key ^ 1).apply(i));
                (
                    Scramble::new(key ^ 2).apply(x),
                    Scramble::new(key ^ 3).apply(y),
                )
            })
            .collect()
    }

    /// Point `index` of the unscrambled four-dimensional sequence, in 32-bit fractions.
    fn sobol_4d(index: u32) -> [u32; 4] {
        [
            index.reverse_bits(),
            reversed_value(&SECOND_TABLES, index).reverse_bits(),
            reversed_value(&THIRD_TABLES, index).reverse_bits(),
            reversed_value(&FOURTH_TABLES, index).reverse_bits(),
        ]
    }

    #[test]
    fn the_four_dimensions_begin_as_an_independent_generator_lists_them() {
        // scipy 1.17.1, `qmc.Sobol(d=4, scramble=False).random(16)` (Joe and Kuo's direction
        // numbers, Gray-code order): the same set as the first 16 points in natural order.
        let want: [[f64; 4]; 16] = [
            [0.0, 0.0, 0.0, 0.0],
            [0.5, 0.5, 0.5, 0.5],
            [0.75, 0.25, 0.25, 0.25],
            [0.25, 0.75, 0.75, 0.75],
            [0.375, 0.375, 0.625, 0.875],
            [0.875, 0.875, 0.125, 0.375],
            [0.625, 0.125, 0.875, 0.625],
            [0.125, 0.625, 0.375, 0.125],
            [0.1875, 0.3125, 0.9375, 0.4375],
            [0.6875, 0.8125, 0.4375, 0.9375],
            [0.9375, 0.0625, 0.6875, 0.1875],
            [0.4375, 0.5625, 0.1875, 0.6875],
            [0.3125, 0.1875, 0.3125, 0.5625],
            [0.8125, 0.6875, 0.8125, 0.0625],
            [0.5625, 0.4375, 0.0625, 0.8125],
            [0.0625, 0.9375, 0.5625, 0.3125],
        ];
        let scale = 1.0 / 4_294_967_296.0;
        let mut got: Vec<[f64; 4]> = (0..16)
            .map(|i| sobol_4d(i).map(|x| x as f64 * scale))
            .collect();
        let mut want = want.to_vec();
        got.sort_by(|a, b| a.partial_cmp(b).unwrap());
        want.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(got, want);
    }

    /// Every elementary box of volume 2^(t - m) (sides 2^-k_j, k_1 + .. + k_4 = m - t) holds
    /// exactly 2^t of the points.
    fn is_net_4d(points: &[[u32; 4]], m: u32, t: u32) -> bool {
        let total = m - t;
        let mut ok = true;
        for k0 in 0..=total {
            for k1 in 0..=total - k0 {
                for k2 in 0..=total - k0 - k1 {
                    let k = [k0, k1, k2, total - k0 - k1 - k2];
                    let mut counts = vec![0u32; 1 << total];
                    for p in points {
                        let mut cell = 0usize;
                        for d in 0..4 {
                            let digits = if k[d] == 0 { 0 } else { p[d] >> (32 - k[d]) };
                            cell = (cell << k[d]) | digits as usize;
                        }
                        counts[cell] += 1;
                    }
                    ok &= counts.iter().all(|&c| c == 1 << t);
                }
            }
        }
        ok
    }

    #[test]
    fn a_batch_of_the_shuffled_scrambled_four_dimensional_sequence_is_a_net() {
        for key in 0..4u64 {
            let seq = Sequence4::new(mix64(key));
            for m in [4u32, 8] {
                let n = 1u32 << m;
                let points: Vec<[u32; 4]> = (0..n)
                    .map(|i| seq.point_in(i, n - 1).map(|x| (x * 4_294_967_296.0) as u32))
                    .collect();
                assert!(
                    is_net_4d(&points, m, 3),
                    "key {key}, m {m}: not a (3, m, 4)-net"
                );
            }
        }
        // The unscrambled sequence is, as the bound on t says.
        let plain: Vec<[u32; 4]> = (0..256).map(sobol_4d).collect();
        assert!(is_net_4d(&plain, 8, 3));
        // The checker can say no to points that are not a net: 256 hashed (independent) ones.
        let random: Vec<[u32; 4]> = (0..256u64)
            .map(|i| {
                let (a, b) = (mix64(2 * i), mix64(2 * i + 1));
                [a as u32, (a >> 32) as u32, b as u32, (b >> 32) as u32]
            })
            .collect();
        assert!(!is_net_4d(&random, 8, 3));
    }

    #[test]
    fn the_unscrambled_points_begin_as_sobol_tabulates_them() {
        // Sobol's first eight points in two dimensions as Joe and Kuo's generator lists them
        // (in Gray-code order, after the origin): (1/2, 1/2), (3/4, 1/4), (1/4, 3/4),
        // (3/8, 3/8), (7/8, 7/8), (5/8, 1/8), (1/8, 5/8). The natural order used here holds
        // the same set.
        let want = [
            (0.0, 0.0),
            (0.5, 0.5),
            (0.75, 0.25),
            (0.25, 0.75),
            (0.375, 0.375),
            (0.875, 0.875),
            (0.625, 0.125),
            (0.125, 0.625),
        ];
        let scale = 1.0 / 4_294_967_296.0;
        let got: Vec<(f64, f64)> = (0..8)
            .map(|i| {
                let (x, y) = sobol_2d(i);
                (x as f64 * scale, y as f64 * scale)
            })
            .collect();
        let mut want_sorted = want.to_vec();
        want_sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mut got_sorted = got.clone();
        got_sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(got_sorted, want_sorted);
    }

    #[test]
    fn every_aligned_block_of_a_shuffled_scrambled_sequence_is_a_net() {
        for key in [0u64, 1, 42, 0xdead_beef, u64::MAX] {
            for m in 0..=10 {
                for block in [0u32, 1, 7] {
                    let pts = scrambled(key, block << m, 1 << m);
                    assert!(is_net(&pts, m), "key {key}, m {m}, block {block}");
                }
            }
        }
    }

    #[test]
    fn the_points_a_batch_draws_are_a_net() {
        // point_in keeps the shuffled index inside the first 2^m: those points form a net too.
        for key in [3u64, 99, 0xfeed] {
            for m in 0..=12 {
                let seq = Sequence::new(key);
                let mask = (1u32 << m) - 1;
                let pts: Vec<(u32, u32)> = (0..1u32 << m)
                    .map(|i| {
                        let (x, y) = seq.point_in(i, mask);
                        ((x * 4_294_967_296.0) as u32, (y * 4_294_967_296.0) as u32)
                    })
                    .collect();
                assert!(is_net(&pts, m), "key {key}, m {m}");
            }
        }
    }

    #[test]
    fn a_misaligned_run_of_independent_points_is_caught_by_the_net_check() {
        // The check can fail: 16 points hashed independently are not a (0, 4, 2)-net.
        let pts: Vec<(u32, u32)> = (0..16u64)
            .map(|i| (mix64(i) as u32, (mix64(i) >> 32) as u32))
            .collect();
        assert!(!is_net(&pts, 4));
    }

    /// Over random keys one point is uniform on the square: mean 1/2 and variance 1/12 per
    /// coordinate, checked with z scores.
    #[test]
    fn a_scrambled_point_is_uniform_over_keys() {
        let n = 100_000u64;
        let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..n {
            let (x, y) = Sequence::new(mix64(k)).point_in(5, u32::MAX);
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
        }
        let nf = n as f64;
        let se_mean = (1.0 / 12.0 / nf).sqrt();
        let z = [
            (sx / nf - 0.5) / se_mean,
            (sy / nf - 0.5) / se_mean,
            // E[x^2] = 1/3, Var(x^2) = 1/5 - 1/9.
            (sxx / nf - 1.0 / 3.0) / ((1.0 / 5.0 - 1.0 / 9.0) / nf).sqrt(),
            // x and y independent: E[xy] = 1/4, Var(xy) = 1/9 - 1/16.
            (sxy / nf - 0.25) / ((1.0 / 9.0 - 1.0 / 16.0) / nf).sqrt(),
        ];
        assert!(z.iter().all(|z| z.abs() < 5.0), "z = {z:?}");
    }
}
