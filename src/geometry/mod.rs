//! Shapes, transforms, a bounding-volume hierarchy and ray casting, all in f64.
//!
//! f64 throughout: paths of kilometres binned at picoseconds need 1e-4 m resolution at 1e3 m,
//! which f32 (about 6e-5 relative) cannot give.

mod aabb;
mod box4;
mod bvh;
mod f64x4;
mod flat4;
mod intersector;
mod pose;
mod primitive;
mod ray;
#[cfg(test)]
mod test_stream;
mod transform;

pub use aabb::Aabb;
pub use bvh::Bvh;
pub use intersector::Intersector;
pub use pose::{POSE_TOLERANCE, Pose, rigid_pose};
pub use primitive::{Hit, Primitive, Shape};
pub use ray::{Ray, surface_offset};
pub use transform::{Transform, TransformStep};

pub use glam::DVec3 as Vec3;

/// An orthonormal basis with `w` along a given direction; used to sample around normals and axes.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    pub u: Vec3,
    pub v: Vec3,
    pub w: Vec3,
}

impl Frame {
    /// A right-handed frame around unit vector `w` (Duff et al. 2017, branchless and continuous).
    pub fn around(w: Vec3) -> Self {
        let sign = 1.0f64.copysign(w.z);
        let a = -1.0 / (sign + w.z);
        let b = w.x * w.y * a;
        let u = Vec3::new(1.0 + sign * w.x * w.x * a, sign * b, -sign * w.x);
        let v = Vec3::new(b, sign + w.y * w.y * a, -w.y);
        Frame { u, v, w }
    }

    pub fn to_world(&self, local: Vec3) -> Vec3 {
        self.u * local.x + self.v * local.y + self.w * local.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_orthonormal_for_any_axis() {
        for w in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.4, 0.866).normalize(),
            Vec3::new(0.0, 1e-12, -1.0).normalize(),
        ] {
            let f = Frame::around(w);
            assert!((f.u.length() - 1.0).abs() < 1e-12);
            assert!((f.v.length() - 1.0).abs() < 1e-12);
            assert!(
                f.u.dot(f.v).abs() < 1e-12
                    && f.u.dot(f.w).abs() < 1e-12
                    && f.v.dot(f.w).abs() < 1e-12
            );
            assert!((f.u.cross(f.v) - f.w).length() < 1e-12);
        }
    }
}
