//! A ray with an f64 origin and unit direction, and the offset used to leave a surface.

use super::Vec3;

#[derive(Debug, Clone, Copy)]
pub struct Ray {
    pub origin: Vec3,
    /// Unit length: hit distances are then path lengths in metres.
    pub direction: Vec3,
}

impl Ray {
    pub fn new(origin: Vec3, direction: Vec3) -> Self {
        Ray { origin, direction }
    }

    pub fn at(&self, t: f64) -> Vec3 {
        self.origin + self.direction * t
    }
}

/// Distance to push a ray origin off a surface so it does not hit that surface again.
///
/// Relative to the coordinates' magnitude: a fixed epsilon is either too large for millimetre
/// scenes or swallowed by rounding in kilometre ones. 1e-9 relative is about 4500 ulps of f64.
pub fn surface_offset(point: Vec3) -> f64 {
    1e-9 * (1.0 + point.abs().max_element())
}
