//! Sampling directions into the eye for one pixel or zone, weighted by the eye's response.
//!
//! Each sample returns a direction and the factor that turns the radiance arriving along it into
//! an unbiased estimate of the pixel's quantity (see `Response`).

use super::sampling::{cone_solid_angle, cosine_cone, uniform_cone};
use crate::geometry::{Frame, Vec3};
use crate::scene::{Eye, Region, Response};
use std::f64::consts::PI;

/// A direction towards the scene and its estimator weight.
pub struct EyeSample {
    pub direction: Vec3,
    pub weight: f64,
}

/// The direction of the point `(u1, u2)` of the unit square mapped into the region, with its
/// weight: the path tracer draws the point from its sampler, the deterministic solver calls it
/// on a regular grid of the square.
pub fn eye_direction(eye: &Eye, region: &Region, u1: f64, u2: f64) -> EyeSample {
    match *region {
        Region::Rect { u0, u1: ue, v0, v1 } => {
            // Uniform on the film rectangle of the tangent plane; there d(omega) = cos^3 du dv.
            let u = u0 + (ue - u0) * u1;
            let v = v0 + (v1 - v0) * u2;
            let d = eye.forward + eye.right * u + eye.up * v;
            let len = d.length();
            let cos = 1.0 / len;
            let area = (ue - u0) * (v1 - v0);
            let weight = match eye.response {
                Response::Radiance => 1.0,
                Response::Isotropic => area * cos.powi(3),
                Response::Flat => area * cos.powi(4),
            };
            EyeSample {
                direction: d / len,
                weight,
            }
        }
        Region::Cone { half_angle_rad } => {
            let frame = Frame {
                u: eye.right,
                v: eye.up,
                w: eye.forward,
            };
            let (local, weight) = match eye.response {
                Response::Radiance => (uniform_cone(half_angle_rad, u1, u2), 1.0),
                Response::Isotropic => (
                    uniform_cone(half_angle_rad, u1, u2),
                    cone_solid_angle(half_angle_rad),
                ),
                Response::Flat => (
                    cosine_cone(half_angle_rad, u1, u2),
                    PI * half_angle_rad.sin().powi(2),
                ),
            };
            EyeSample {
                direction: frame.to_world(local),
                weight,
            }
        }
    }
}
