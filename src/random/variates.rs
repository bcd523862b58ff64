//! Random variates (Poisson, normal) drawn from the counter-based [`SampleRng`], so every noisy
//! value is keyed by (seed, item, sample) and reproducible.

use super::stream::SampleRng;

/// Standard normal by Box-Muller (one of the pair; the generator is cheap).
pub fn standard_normal(rng: &mut SampleRng) -> f64 {
    let u1 = 1.0 - rng.next_f64(); // (0, 1]: keeps ln finite
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// A Poisson variate of mean `mean` (>= 0; a non-finite or negative mean gives 0).
///
/// Below mean 10: inversion by sequential search (exact). At and above: Hormann's PTRS
/// transformed rejection ("The transformed rejection method for generating Poisson random
/// variables", 1993), exact and O(1) for any mean.
pub fn poisson(rng: &mut SampleRng, mean: f64) -> f64 {
    if !mean.is_finite() || mean <= 0.0 {
        return 0.0;
    }
    if mean < 10.0 {
        let mut k = 0.0;
        let mut p = (-mean).exp();
        let mut cumulative = p;
        let u = rng.next_f64();
        while u > cumulative && k < 1000.0 {
            k += 1.0;
            p *= mean / k;
            cumulative += p;
        }
        return k;
    }
    let ln_mean = mean.ln();
    let b = 0.931 + 2.53 * mean.sqrt();
    let a = -0.059 + 0.024_83 * b;
    let inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
    let v_r = 0.9277 - 3.6224 / (b - 2.0);
    loop {
        let u = rng.next_f64() - 0.5;
        let v = rng.next_f64();
        let us = 0.5 - u.abs();
        let k = ((2.0 * a / us + b) * u + mean + 0.43).floor();
        if us >= 0.07 && v <= v_r {
            return k;
        }
        if k < 0.0 || (us < 0.013 && v > us) {
            continue;
        }
        let lhs = (v * inv_alpha / (a / (us * us) + b)).ln();
        let rhs = -mean + k * ln_mean - ln_factorial(k);
        if lhs <= rhs {
            return k;
        }
    }
}

/// ln(k!) by Stirling's series beyond 10 (error below 1e-10), exactly below.
fn ln_factorial(k: f64) -> f64 {
    if k < 10.0 {
        let mut f = 1.0;
        let mut i = 2.0;
        while i <= k {
            f *= i;
            i += 1.0;
        }
        f.ln()
    } else {
        let n = k + 1.0;
        (n - 0.5) * n.ln() - n + 0.5 * (2.0 * std::f64::consts::PI).ln() + 1.0 / (12.0 * n)
            - 1.0 / (360.0 * n * n * n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean and variance of the Poisson variates match the mean, at small and large means, with
    /// z scores from the exact sampling variances (Var(mean_hat) = m/n,
    /// Var(var_hat) ~ (m + 2 m^2)/n for the Poisson's fourth central moment m + 3 m^2).
    #[test]
    fn poisson_has_the_right_mean_and_variance() {
        let n = 100_000u64;
        for &m in &[1e-3, 0.7, 9.9, 10.0, 37.5, 1e6] {
            let (mut s, mut s2) = (0.0, 0.0);
            for i in 0..n {
                let x = poisson(&mut SampleRng::new(11, i, 0), m);
                s += x;
                s2 += x * x;
            }
            let mean = s / n as f64;
            let var = s2 / n as f64 - mean * mean;
            let z_mean = (mean - m) / (m / n as f64).sqrt();
            let z_var = (var - m) / ((m + 2.0 * m * m) / n as f64).sqrt();
            assert!(z_mean.abs() < 5.0, "mean {m}: got {mean}, z {z_mean}");
            assert!(z_var.abs() < 5.0, "mean {m}: variance {var}, z {z_var}");
        }
    }

    #[test]
    fn normal_has_unit_variance() {
        let n = 100_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for i in 0..n {
            let x = standard_normal(&mut SampleRng::new(3, i, 0));
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let z_mean = mean / (1.0 / n as f64).sqrt();
        let z_var = (s2 / n as f64 - 1.0) / (2.0 / n as f64).sqrt();
        assert!(z_mean.abs() < 5.0 && z_var.abs() < 5.0, "{z_mean} {z_var}");
    }

    #[test]
    fn degenerate_means_give_zero() {
        let mut r = SampleRng::new(0, 0, 0);
        assert_eq!(poisson(&mut r, 0.0), 0.0);
        assert_eq!(poisson(&mut r, -1.0), 0.0);
        assert_eq!(poisson(&mut r, f64::NAN), 0.0);
    }
}
