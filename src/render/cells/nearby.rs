//! How close other surfaces come to a point: where a second surface is near, light passes
//! between them in short paths whose form factors and delays change quickly, and sampling there
//! must be finer than elsewhere.

use crate::geometry::{Shape, Vec3};
use crate::scene::{Material, Scene};

/// Scenes with more primitives than this are not searched (the search is linear): callers then
/// sample uniformly.
pub const MAX_PRIMITIVES: usize = 256;

/// Distance from `point` (on primitive `own`) to the nearest other non-virtual primitive that is
/// not coplanar with `own`, or infinity when there is none or the scene is too large to search.
/// For a parallelogram the point's projection is clamped to its edges in the parallelogram's own
/// coordinates, which is exact for rectangles and never shorter than the true distance otherwise.
pub fn distance_to_other_surfaces(scene: &Scene, own: u32, point: Vec3) -> f64 {
    if scene.primitives.len() > MAX_PRIMITIVES {
        return f64::INFINITY;
    }
    let own_normal = plane_normal(&scene.primitives[own as usize].shape);
    let mut nearest = f64::INFINITY;
    for (i, p) in scene.primitives.iter().enumerate() {
        if i == own as usize || scene.materials[p.material as usize] == Material::Virtual {
            continue;
        }
        if let (Some(a), Some(b)) = (own_normal, plane_normal(&p.shape)) {
            if a.cross(b).length() < 1e-6 {
                continue;
            }
        }
        nearest = nearest.min(distance_to_shape(&p.shape, point));
    }
    nearest
}

fn plane_normal(shape: &Shape) -> Option<Vec3> {
    match *shape {
        Shape::Parallelogram { u, v, .. } => Some(u.cross(v).normalize()),
        Shape::Triangle { e1, e2, .. } => Some(e1.cross(e2).normalize()),
        Shape::Sphere { .. } => None,
    }
}

fn distance_to_shape(shape: &Shape, point: Vec3) -> f64 {
    match *shape {
        Shape::Parallelogram { corner, u, v } => {
            let (s, t) = coordinates(point - corner, u, v);
            (corner + u * s.clamp(0.0, 1.0) + v * t.clamp(0.0, 1.0) - point).length()
        }
        Shape::Triangle { p0, e1, e2 } => {
            // Clamp into the triangle in its own coordinates (s, t >= 0, s + t <= 1).
            let (s, t) = coordinates(point - p0, e1, e2);
            let (mut s, mut t) = (s.max(0.0), t.max(0.0));
            if s + t > 1.0 {
                let excess = 0.5 * (s + t - 1.0);
                s = (s - excess).clamp(0.0, 1.0);
                t = (1.0 - s).min((t - excess).max(0.0));
            }
            (p0 + e1 * s + e2 * t - point).length()
        }
        Shape::Sphere { center, radius } => ((point - center).length() - radius).abs(),
    }
}

/// Coordinates (s, t) of `d` in the basis u, v of its plane.
fn coordinates(d: Vec3, u: Vec3, v: Vec3) -> (f64, f64) {
    let (uu, uv, vv) = (u.dot(u), u.dot(v), v.dot(v));
    let (du, dv) = (d.dot(u), d.dot(v));
    let det = uu * vv - uv * uv;
    ((du * vv - dv * uv) / det, (dv * uu - du * uv) / det)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rectangle_is_as_far_as_its_nearest_point() {
        let floor = Shape::Parallelogram {
            corner: Vec3::new(0.0, 0.0, 0.0),
            u: Vec3::new(2.0, 0.0, 0.0),
            v: Vec3::new(0.0, 2.0, 0.0),
        };
        // Above the inside: straight down; beyond an edge: to the edge.
        assert!((distance_to_shape(&floor, Vec3::new(1.0, 1.0, 0.3)) - 0.3).abs() < 1e-12);
        let d = distance_to_shape(&floor, Vec3::new(3.0, 1.0, 1.0));
        assert!((d - 2f64.sqrt()).abs() < 1e-12, "{d}");
        let tri = Shape::Triangle {
            p0: Vec3::new(0.0, 0.0, 0.0),
            e1: Vec3::new(1.0, 0.0, 0.0),
            e2: Vec3::new(0.0, 1.0, 0.0),
        };
        // Beyond the hypotenuse, level with it: to its midpoint.
        let d = distance_to_shape(&tri, Vec3::new(1.0, 1.0, 0.0));
        assert!((d - 0.5f64.sqrt()).abs() < 1e-12, "{d}");
    }
}
