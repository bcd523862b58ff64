//! Direction sampling: cosine-weighted hemispheres, cones and spheres, in a local frame (z up).

use crate::geometry::Vec3;
use std::f64::consts::PI;

/// Cosine-weighted direction about +z; pdf cos(theta) / pi.
#[inline]
pub fn cosine_hemisphere(u1: f64, u2: f64) -> Vec3 {
    let r = u1.sqrt();
    let phi = 2.0 * PI * u2;
    Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u1).max(0.0).sqrt())
}

/// Uniform direction within `half_angle` of +z (up to pi: the whole sphere); pdf 1 / solid angle.
#[inline]
pub fn uniform_cone(half_angle: f64, u1: f64, u2: f64) -> Vec3 {
    let one_minus_cos_max = one_minus_cos(half_angle);
    let one_minus_cos_t = u1 * one_minus_cos_max;
    let cos_t = 1.0 - one_minus_cos_t;
    // sin^2 = (1 - cos)(1 + cos), without cancellation for narrow cones.
    let sin_t = (one_minus_cos_t * (2.0 - one_minus_cos_t)).max(0.0).sqrt();
    let phi = 2.0 * PI * u2;
    Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

/// Cosine-weighted direction within `half_angle` (at most pi/2) of +z; pdf cos / (pi sin^2 a).
#[inline]
pub fn cosine_cone(half_angle: f64, u1: f64, u2: f64) -> Vec3 {
    let sin2_t = u1 * half_angle.sin().powi(2);
    let phi = 2.0 * PI * u2;
    let sin_t = sin2_t.sqrt();
    Vec3::new(
        sin_t * phi.cos(),
        sin_t * phi.sin(),
        (1.0 - sin2_t).max(0.0).sqrt(),
    )
}

/// 1 - cos(a), accurate for small a.
#[inline]
pub fn one_minus_cos(a: f64) -> f64 {
    2.0 * (0.5 * a).sin().powi(2)
}

/// Solid angle of a cone of half-angle `a`.
pub fn cone_solid_angle(a: f64) -> f64 {
    2.0 * PI * one_minus_cos(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::SampleRng;

    /// E[cos] under the cosine-weighted hemisphere is 2/3, variance 1/2 - 4/9 = 1/18.
    #[test]
    fn cosine_hemisphere_has_the_right_mean_cosine() {
        let n = 100_000;
        let mut rng = SampleRng::new(1, 0, 0);
        let mean: f64 = (0..n)
            .map(|_| cosine_hemisphere(rng.next_f64(), rng.next_f64()).z)
            .sum::<f64>()
            / n as f64;
        let z = (mean - 2.0 / 3.0) / (1.0f64 / 18.0 / n as f64).sqrt();
        assert!(z.abs() < 5.0, "z = {z}");
    }

    #[test]
    fn cone_samples_stay_inside_the_cone_and_are_unit() {
        let mut rng = SampleRng::new(2, 0, 0);
        for a in [1e-6, 0.3, 1.5, PI] {
            for _ in 0..1000 {
                let d = uniform_cone(a, rng.next_f64(), rng.next_f64());
                assert!((d.length() - 1.0).abs() < 1e-12);
                assert!(d.z >= a.cos() - 1e-12);
                if a <= PI / 2.0 {
                    let c = cosine_cone(a, rng.next_f64(), rng.next_f64());
                    assert!(c.z >= a.cos() - 1e-12 && (c.length() - 1.0).abs() < 1e-12);
                }
            }
        }
        assert!((cone_solid_angle(PI) - 4.0 * PI).abs() < 1e-12);
    }
}
