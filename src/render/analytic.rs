//! Closed-form TPRFs for simple scenes, used as ground truth by the tests and by users as sanity
//! checks (docs/ground-truths.md).

use crate::tprf::TimeAxis;

/// Point light of intensity `intensity_j_per_sr` and point eye together at height `h` over an
/// infinite Lambertian plane of albedo `rho`; the eye faces the plane and is cosine-weighted
/// (flat) and sees a cone of half-angle `half_angle_rad`. Energy per bin, J m^-2.
///
/// E(l) = 64 rho I h^3 / l^6 on [2h, 2h / cos a], so a bin [la, lb] holds
/// (64 / 5) rho I h^3 (la^-5 - lb^-5) after clipping to that range.
pub fn plane_flat(
    axis: &TimeAxis,
    rho: f64,
    intensity_j_per_sr: f64,
    h: f64,
    half_angle_rad: f64,
) -> Vec<f64> {
    let (lo, hi) = (2.0 * h, 2.0 * h / half_angle_rad.cos());
    per_bin(axis, lo, hi, |la, lb| {
        64.0 / 5.0 * rho * intensity_j_per_sr * h.powi(3) * (la.powi(-5) - lb.powi(-5))
    })
}

/// As [`plane_flat`] for an isotropic eye: E(l) = 32 rho I h^2 / l^5, per bin 8 rho I h^2 (la^-4 - lb^-4).
pub fn plane_isotropic(
    axis: &TimeAxis,
    rho: f64,
    intensity_j_per_sr: f64,
    h: f64,
    half_angle_rad: f64,
) -> Vec<f64> {
    let (lo, hi) = (2.0 * h, 2.0 * h / half_angle_rad.cos());
    per_bin(axis, lo, hi, |la, lb| {
        8.0 * rho * intensity_j_per_sr * h * h * (la.powi(-4) - lb.powi(-4))
    })
}

/// Fluence of bounce `k` (k >= 1) at the centre of a closed Lambertian sphere of radius `r` with
/// an isotropic point light at the centre: every bounce leaves the radiosity uniform, so bounce k
/// carries 4 rho^k I / r^2 in all.
pub fn sphere_bounce_total(rho: f64, intensity_j_per_sr: f64, r: f64, k: u32) -> f64 {
    4.0 * rho.powi(k as i32) * intensity_j_per_sr / (r * r)
}

/// Share of the sphere's second bounce in each bin: it arrives at l = 2r + c with the chord c
/// distributed as c / (2 r^2) on [0, 2r], so the CDF is (c / 2r)^2.
pub fn sphere_second_bounce_shares(axis: &TimeAxis, r: f64) -> Vec<f64> {
    let cdf = |l: f64| ((l - 2.0 * r) / (2.0 * r)).clamp(0.0, 1.0).powi(2);
    (0..axis.count)
        .map(|i| cdf(axis.bin_start_m(i + 1)) - cdf(axis.bin_start_m(i)))
        .collect()
}

/// Integrate a density over each bin's overlap with [lo, hi], given its antiderivative form
/// `mass(la, lb)` for la <= lb inside the support.
fn per_bin(axis: &TimeAxis, lo: f64, hi: f64, mass: impl Fn(f64, f64) -> f64) -> Vec<f64> {
    (0..axis.count)
        .map(|i| {
            let la = axis.bin_start_m(i).max(lo);
            let lb = axis.bin_start_m(i + 1).min(hi);
            if la < lb { mass(la, lb) } else { 0.0 }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Over the full hemisphere the bins must add up to the totals in docs/ground-truths.md,
    /// 2 rho I / (5 h^2) flat and rho I / (2 h^2) isotropic.
    #[test]
    fn plane_bins_sum_to_the_steady_state_totals() {
        let axis = TimeAxis::from_path_m(0.0, 0.5, 200_000);
        let (rho, i, h) = (0.5, 1.0 / (4.0 * std::f64::consts::PI), 1.3);
        let flat: f64 = plane_flat(&axis, rho, i, h, 89.999f64.to_radians())
            .iter()
            .sum();
        let iso: f64 = plane_isotropic(&axis, rho, i, h, 89.999f64.to_radians())
            .iter()
            .sum();
        assert!(
            (flat / (2.0 * rho * i / (5.0 * h * h)) - 1.0).abs() < 1e-6,
            "{flat}"
        );
        assert!(
            (iso / (rho * i / (2.0 * h * h)) - 1.0).abs() < 1e-3,
            "{iso}"
        );
    }

    #[test]
    fn sphere_second_bounce_shares_sum_to_one() {
        let axis = TimeAxis::from_path_m(0.0, 0.01, 1000);
        let s: f64 = sphere_second_bounce_shares(&axis, 1.0).iter().sum();
        assert!((s - 1.0).abs() < 1e-12);
    }
}
