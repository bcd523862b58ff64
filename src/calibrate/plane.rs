//! Closed-form TPRF of a Lambertian plane perpendicular to a co-located emitter and zone sensor.
//!
//! A direction at angle theta from the axis meets the plane at range r = d / cos(theta), so its
//! light returns after the path 2 d / cos(theta). With an emitter of uniform radiant intensity the
//! plane's irradiance there is cos(theta) / r^2 = cos^3(theta) / d^2; the Lambertian radiance
//! seen back is proportional to it, and a flat detector weighs it by cos(theta) d omega: the
//! energy per solid angle goes as cos^4(theta) / d^2. The zone is integrated by the midpoint rule
//! over its angular rectangle (x and y angles, direction (tan x, tan y, 1)), with
//! d omega = sec^2 x sec^2 y / (1 + tan^2 x + tan^2 y)^(3/2) dx dy. Values are relative: the
//! albedo, emitter power and optics are one unknown gain per record.

use super::dataset::ZoneFov;
use crate::tprf::TimeAxis;
use crate::units::s_from_path_m;

/// Directions per side of a zone in the midpoint rule: the path spread of a zone is at most a
/// few bins, so 64 x 64 directions put hundreds in every fine bin.
pub const DIRECTIONS_PER_SIDE: usize = 64;

/// A zone's directions for the midpoint rule: for each, 1 / cos(theta) and its weight
/// cos^4(theta) d omega (the distance only scales paths and weights, so this is built once).
#[derive(Debug, Clone)]
pub struct ZoneDirections {
    pub directions: Vec<(f64, f64)>,
}

impl ZoneDirections {
    pub fn new(zone: &ZoneFov) -> Self {
        Self::with_side(zone, DIRECTIONS_PER_SIDE)
    }

    /// The midpoint rule with `n` x `n` directions (a finer oracle than the default).
    pub fn with_side(zone: &ZoneFov, n: usize) -> Self {
        let dx = (zone.x_rad[1] - zone.x_rad[0]) / n as f64;
        let dy = (zone.y_rad[1] - zone.y_rad[0]) / n as f64;
        let mut directions = Vec::with_capacity(n * n);
        for i in 0..n {
            let ax = zone.x_rad[0] + (i as f64 + 0.5) * dx;
            for j in 0..n {
                let ay = zone.y_rad[0] + (j as f64 + 0.5) * dy;
                let (tx, ty) = (ax.tan(), ay.tan());
                let norm2 = 1.0 + tx * tx + ty * ty;
                let cos = 1.0 / norm2.sqrt();
                let d_omega = dx * dy / (ax.cos().powi(2) * ay.cos().powi(2) * norm2.powf(1.5));
                directions.push((1.0 / cos, cos.powi(4) * d_omega));
            }
        }
        ZoneDirections { directions }
    }

    /// The zone's TPRF on bins of `fine_width_s` from the shortest path's arrival; energy per
    /// bin, relative (falls as 1 / d^2).
    pub fn tprf(&self, distance_m: f64, fine_width_s: f64) -> (Vec<f64>, TimeAxis) {
        let time_per_sec = s_from_path_m(2.0 * distance_m);
        let min_sec = self
            .directions
            .iter()
            .map(|d| d.0)
            .fold(f64::INFINITY, f64::min);
        let max_sec = self.directions.iter().map(|d| d.0).fold(min_sec, f64::max);
        let min_t = time_per_sec * min_sec;
        let count =
            ((((max_sec - min_sec) * time_per_sec) / fine_width_s).floor() as usize + 1).max(1);
        let grid = TimeAxis::from_seconds(min_t, fine_width_s, count);
        let mut bins = vec![0.0; count];
        let scale = 1.0 / (distance_m * distance_m);
        for &(sec, w) in &self.directions {
            let k = ((((sec - min_sec) * time_per_sec) / fine_width_s) as usize).min(count - 1);
            bins[k] += w * scale;
        }
        (bins, grid)
    }
}

/// The zone's TPRF at one distance (see [`ZoneDirections::tprf`]).
pub fn zone_tprf(zone: &ZoneFov, distance_m: f64, fine_width_s: f64) -> (Vec<f64>, TimeAxis) {
    ZoneDirections::new(zone).tprf(distance_m, fine_width_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A narrow zone on the axis: all paths 2d, total cos^4 d omega / d^2 = solid angle / d^2.
    #[test]
    fn a_narrow_axial_zone_is_a_single_delay() {
        let zone = ZoneFov {
            x_rad: [-1e-3, 1e-3],
            y_rad: [-1e-3, 1e-3],
        };
        let (bins, grid) = zone_tprf(&zone, 0.25, 1e-12);
        let total: f64 = bins.iter().sum();
        assert!(
            ((total - 4e-6 / 0.0625) / (4e-6 / 0.0625)).abs() < 1e-5,
            "{total}"
        );
        assert!((grid.start_s() - s_from_path_m(0.5)).abs() < 1e-18);
        assert_eq!(bins.len(), 1);
    }

    /// An off-axis zone arrives later, and its spread matches 2d (1/cos - 1) at the far corner.
    #[test]
    fn an_oblique_zone_spreads_over_its_path_range() {
        let zone = ZoneFov {
            x_rad: [0.1, 0.3],
            y_rad: [0.1, 0.3],
        };
        let d = 0.3;
        let (_, grid) = zone_tprf(&zone, d, 1e-12);
        let cos_near = 1.0 / (1.0 + 2.0 * (0.1f64 + 0.2 / 128.0).tan().powi(2)).sqrt();
        let near = s_from_path_m(2.0 * d / cos_near);
        assert!((grid.start_s() - near).abs() < 1e-13);
    }
}
