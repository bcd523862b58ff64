//! The normal distribution's density, CDF and their ramp integral, with tails that stay finite.

use std::f64::consts::{PI, SQRT_2};

/// Standard normal density.
pub fn normal_pdf(u: f64) -> f64 {
    (-0.5 * u * u).exp() / (2.0 * PI).sqrt()
}

/// Standard normal CDF, through `erfc` so the lower tail keeps its relative precision.
pub fn normal_cdf(u: f64) -> f64 {
    0.5 * libm::erfc(-u / SQRT_2)
}

/// Natural log of `erfc(x)`, finite for every x: `libm::erfc` underflows past x of about 26, where
/// the asymptotic series (Abramowitz and Stegun 7.1.23) is already exact to double precision.
pub fn ln_erfc(x: f64) -> f64 {
    if x < 20.0 {
        libm::erfc(x).ln()
    } else {
        let inv2 = 1.0 / (2.0 * x * x);
        let series = 1.0 - inv2 + 3.0 * inv2 * inv2 - 15.0 * inv2 * inv2 * inv2;
        -x * x - (x * PI.sqrt()).ln() + series.ln()
    }
}

/// `E[max(z - X, 0)]` for X standard normal: the integral of the CDF up to z.
pub fn normal_ramp(z: f64) -> f64 {
    z * normal_cdf(z) + normal_pdf(z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdf_matches_known_values() {
        // Tabulated values of the standard normal CDF.
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-16);
        assert!((normal_cdf(1.0) - 0.841_344_746_068_542_9).abs() < 1e-15);
        assert!((normal_cdf(-3.0) - 0.001_349_898_031_630_094_6).abs() < 1e-17);
    }

    #[test]
    fn ln_erfc_is_continuous_across_the_switch() {
        let below = libm::erfc(19.999_999).ln();
        let above = ln_erfc(20.000_001);
        assert!((below - above).abs() < 1e-4, "{below} {above}");
        assert!(ln_erfc(1e5).is_finite());
    }

    #[test]
    fn ramp_tends_to_its_asymptotes() {
        assert!(normal_ramp(-40.0) >= 0.0 && normal_ramp(-40.0) < 1e-300);
        assert!((normal_ramp(40.0) - 40.0).abs() < 1e-12);
    }
}
