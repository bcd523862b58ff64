//! Affine transforms built from a list of steps (scale, rotate, translate, look-at), first step first.

use super::Vec3;
use glam::{DAffine3, DMat3, DQuat};

/// One step of a transform. Steps apply in list order: `[scale, rotate, translate]` scales first,
/// as Mitsuba's `translate @ rotate @ scale` does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TransformStep {
    Translate(Vec3),
    /// Right-handed rotation about `axis` (need not be unit) by `angle_deg`.
    Rotate {
        axis: Vec3,
        angle_deg: f64,
    },
    Scale(Vec3),
    /// Place local +z along `target - origin`, local +y towards `up`, local origin at `origin`.
    LookAt {
        origin: Vec3,
        target: Vec3,
        up: Vec3,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    affine: DAffine3,
}

/// Why a transform step cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransformError {
    #[error("rotation axis has zero length")]
    ZeroAxis,
    #[error("look_at target equals origin, so there is no direction")]
    LookAtNoDirection,
    #[error("look_at up is parallel to the view direction")]
    LookAtUpParallel,
    #[error("scale has a zero component, which flattens the shape")]
    ZeroScale,
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        affine: DAffine3::IDENTITY,
    };

    pub fn from_steps(steps: &[TransformStep]) -> Result<Self, TransformError> {
        let mut affine = DAffine3::IDENTITY;
        for step in steps {
            let next = match *step {
                TransformStep::Translate(t) => DAffine3::from_translation(t),
                TransformStep::Rotate { axis, angle_deg } => {
                    let len = axis.length();
                    if !(len > 0.0) {
                        return Err(TransformError::ZeroAxis);
                    }
                    DAffine3::from_quat(DQuat::from_axis_angle(axis / len, angle_deg.to_radians()))
                }
                TransformStep::Scale(s) => {
                    if s.x == 0.0 || s.y == 0.0 || s.z == 0.0 {
                        return Err(TransformError::ZeroScale);
                    }
                    DAffine3::from_scale(s)
                }
                TransformStep::LookAt { origin, target, up } => {
                    let dir = target - origin;
                    if !(dir.length() > 0.0) {
                        return Err(TransformError::LookAtNoDirection);
                    }
                    let z = dir.normalize();
                    let x = up.cross(z);
                    if !(x.length() > 1e-12 * up.length()) {
                        return Err(TransformError::LookAtUpParallel);
                    }
                    let x = x.normalize();
                    let y = z.cross(x);
                    DAffine3::from_mat3_translation(DMat3::from_cols(x, y, z), origin)
                }
            };
            affine = next * affine;
        }
        Ok(Transform { affine })
    }

    pub fn point(&self, p: Vec3) -> Vec3 {
        self.affine.transform_point3(p)
    }

    pub fn vector(&self, v: Vec3) -> Vec3 {
        self.affine.transform_vector3(v)
    }

    /// The scale factor if the linear part is a rotation times a uniform scale (a sphere stays a
    /// sphere), else `None`.
    pub fn uniform_scale(&self) -> Option<f64> {
        let m = self.affine.matrix3;
        let (a, b, c) = (m.x_axis.length(), m.y_axis.length(), m.z_axis.length());
        let s = (a + b + c) / 3.0;
        let tol = 1e-9 * s;
        let orthogonal = m.x_axis.dot(m.y_axis).abs() <= tol * s
            && m.y_axis.dot(m.z_axis).abs() <= tol * s
            && m.z_axis.dot(m.x_axis).abs() <= tol * s;
        if (a - s).abs() <= tol && (b - s).abs() <= tol && (c - s).abs() <= tol && orthogonal {
            Some(s)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-12
    }

    #[test]
    fn steps_apply_in_list_order() {
        let t = Transform::from_steps(&[
            TransformStep::Scale(Vec3::new(2.0, 1.0, 1.0)),
            TransformStep::Rotate {
                axis: Vec3::Z,
                angle_deg: 90.0,
            },
            TransformStep::Translate(Vec3::new(0.0, 0.0, 5.0)),
        ])
        .unwrap();
        // (1,0,0) -> scale (2,0,0) -> rotate (0,2,0) -> translate (0,2,5)
        assert!(close(t.point(Vec3::X), Vec3::new(0.0, 2.0, 5.0)));
        assert!(close(t.vector(Vec3::X), Vec3::new(0.0, 2.0, 0.0)));
        assert_eq!(t.uniform_scale(), None);
    }

    #[test]
    fn look_at_points_local_z_at_the_target() {
        let t = Transform::from_steps(&[TransformStep::LookAt {
            origin: Vec3::new(0.0, 0.0, 3.9),
            target: Vec3::ZERO,
            up: Vec3::Y,
        }])
        .unwrap();
        assert!(close(t.vector(Vec3::Z), -Vec3::Z));
        assert!(close(t.vector(Vec3::Y), Vec3::Y));
        assert!(close(t.point(Vec3::ZERO), Vec3::new(0.0, 0.0, 3.9)));
        assert!((t.uniform_scale().unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_steps_are_errors() {
        assert_eq!(
            Transform::from_steps(&[TransformStep::Rotate {
                axis: Vec3::ZERO,
                angle_deg: 1.0
            }]),
            Err(TransformError::ZeroAxis)
        );
        assert_eq!(
            Transform::from_steps(&[TransformStep::Scale(Vec3::new(1.0, 0.0, 1.0))]),
            Err(TransformError::ZeroScale)
        );
        let parallel = TransformStep::LookAt {
            origin: Vec3::ZERO,
            target: Vec3::Z,
            up: Vec3::Z,
        };
        assert_eq!(
            Transform::from_steps(&[parallel]),
            Err(TransformError::LookAtUpParallel)
        );
    }
}
