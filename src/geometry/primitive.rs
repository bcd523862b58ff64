//! The three primitive shapes the renderer intersects: triangles, parallelograms and spheres.

use super::{Aabb, Ray, Vec3};

/// A shape in world coordinates. Orientation matters for emitters (they emit on the side the
/// normal points to); scattering surfaces are two-sided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Vertices `p0`, `p0 + e1`, `p0 + e2`; normal along `e1 x e2`.
    Triangle { p0: Vec3, e1: Vec3, e2: Vec3 },
    /// Points `corner + a u + b v` for a, b in [0, 1]; normal along `u x v`.
    Parallelogram { corner: Vec3, u: Vec3, v: Vec3 },
    /// Outward normal.
    Sphere { center: Vec3, radius: f64 },
}

/// A shape with what it is made of: a material index, and the light index if it emits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Primitive {
    pub shape: Shape,
    pub material: u32,
    pub emitter: Option<u32>,
}

/// The nearest intersection along a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub t: f64,
    /// Unit geometric normal as the shape defines it (not flipped towards the ray).
    pub normal: Vec3,
    pub primitive: u32,
}

impl Shape {
    pub fn bounds(&self) -> Aabb {
        match *self {
            Shape::Triangle { p0, e1, e2 } => Aabb::from_points(&[p0, p0 + e1, p0 + e2]),
            Shape::Parallelogram { corner, u, v } => {
                Aabb::from_points(&[corner, corner + u, corner + v, corner + u + v])
            }
            Shape::Sphere { center, radius } => Aabb {
                min: center - Vec3::splat(radius),
                max: center + Vec3::splat(radius),
            },
        }
    }

    pub fn area(&self) -> f64 {
        match *self {
            Shape::Triangle { e1, e2, .. } => 0.5 * e1.cross(e2).length(),
            Shape::Parallelogram { u, v, .. } => u.cross(v).length(),
            Shape::Sphere { radius, .. } => 4.0 * std::f64::consts::PI * radius * radius,
        }
    }

    /// True when the shape has (numerically) no area: collinear edges or a zero radius.
    pub fn is_degenerate(&self) -> bool {
        match *self {
            Shape::Triangle { e1, e2, .. } | Shape::Parallelogram { u: e1, v: e2, .. } => {
                !(e1.cross(e2).length() > 1e-12 * e1.length() * e2.length())
                    || e1.length() == 0.0
                    || e2.length() == 0.0
            }
            Shape::Sphere { radius, .. } => !(radius > 0.0),
        }
    }

    /// Distance to the nearest intersection in `(t_min, t_max)` and the normal there: the
    /// shape's own Möller-Trumbore test. Rays are cast with the BVH's prepared tests
    /// (intersector.rs); this stays as their independent check.
    #[cfg(test)]
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<(f64, Vec3)> {
        let t = self.distance(ray, t_min, t_max)?;
        Some((t, self.normal_at(ray.at(t))))
    }

    /// Distance to the nearest intersection in `(t_min, t_max)`, without the normal: a ray
    /// tests many candidates and keeps one, so the normal (a square root and a division for
    /// the flat shapes) is worked out once, for the winner ([`Shape::normal_at`]).
    #[inline]
    pub fn distance(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
        match *self {
            Shape::Triangle { p0, e1, e2 } => {
                let (t, a, b) = plane_param(ray, p0, e1, e2)?;
                (a >= 0.0 && b >= 0.0 && a + b <= 1.0 && t > t_min && t < t_max).then_some(t)
            }
            Shape::Parallelogram { corner, u, v } => {
                let (t, a, b) = plane_param(ray, corner, u, v)?;
                ((0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b) && t > t_min && t < t_max)
                    .then_some(t)
            }
            Shape::Sphere { center, radius } => {
                // Distance from the centre to the ray's closest point, computed from the
                // perpendicular component so large offsets do not cancel catastrophically.
                let f = ray.origin - center;
                let b = f.dot(ray.direction);
                let perp = f - b * ray.direction;
                let disc = radius * radius - perp.length_squared();
                if disc < 0.0 {
                    return None;
                }
                let root = disc.sqrt();
                // Stable pair of roots: q has no cancellation, c / q gives the other.
                let q = -b - root.copysign(b);
                let c = f.length_squared() - radius * radius;
                let (mut t0, mut t1) = (q, if q != 0.0 { c / q } else { -b + root });
                if t0 > t1 {
                    std::mem::swap(&mut t0, &mut t1);
                }
                if t0 > t_min && t0 < t_max {
                    Some(t0)
                } else if t1 > t_min && t1 < t_max {
                    Some(t1)
                } else {
                    None
                }
            }
        }
    }

    /// The unit normal as the shape defines it (not flipped towards a ray) at `point`, a point
    /// on the shape.
    #[inline]
    pub fn normal_at(&self, point: Vec3) -> Vec3 {
        match *self {
            Shape::Triangle { e1, e2, .. } => e1.cross(e2).normalize(),
            Shape::Parallelogram { u, v, .. } => u.cross(v).normalize(),
            Shape::Sphere { center, radius } => (point - center) / radius,
        }
    }
}

/// Möller-Trumbore: the ray parameter and the coordinates (a, b) of the hit in the plane spanned
/// by `e1`, `e2` from `p0`. `None` when the ray is parallel to the plane.
#[inline]
fn plane_param(ray: &Ray, p0: Vec3, e1: Vec3, e2: Vec3) -> Option<(f64, f64, f64)> {
    let p = ray.direction.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - p0;
    let a = s.dot(p) * inv;
    let q = s.cross(e1);
    let b = ray.direction.dot(q) * inv;
    let t = e2.dot(q) * inv;
    Some((t, a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn down_from(x: f64, y: f64) -> Ray {
        Ray::new(Vec3::new(x, y, 1.0), -Vec3::Z)
    }

    #[test]
    fn parallelogram_and_triangle_hits_respect_their_edges() {
        let quad = Shape::Parallelogram {
            corner: Vec3::ZERO,
            u: Vec3::X,
            v: Vec3::Y,
        };
        let (t, n) = quad.intersect(&down_from(0.5, 0.5), 0.0, 10.0).unwrap();
        assert_eq!(t, 1.0);
        assert_eq!(n, Vec3::Z);
        assert!(quad.intersect(&down_from(1.5, 0.5), 0.0, 10.0).is_none());
        assert!(quad.intersect(&down_from(0.5, 0.5), 0.0, 0.9).is_none());
        let tri = Shape::Triangle {
            p0: Vec3::ZERO,
            e1: Vec3::X,
            e2: Vec3::Y,
        };
        assert!(tri.intersect(&down_from(0.2, 0.2), 0.0, 10.0).is_some());
        assert!(tri.intersect(&down_from(0.6, 0.6), 0.0, 10.0).is_none());
        assert_eq!(tri.area(), 0.5);
    }

    #[test]
    fn sphere_hits_from_outside_and_inside_at_kilometre_offsets() {
        let far = Vec3::new(1000.0, 0.0, 0.0);
        let s = Shape::Sphere {
            center: far,
            radius: 1e-3,
        };
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        let (t, n) = s.intersect(&ray, 0.0, f64::INFINITY).unwrap();
        assert!((t - (1000.0 - 1e-3)).abs() < 1e-9, "t = {t}");
        assert!((n + Vec3::X).length() < 1e-6);
        let inside = Ray::new(far, Vec3::Y);
        let (t, n) = s.intersect(&inside, 0.0, f64::INFINITY).unwrap();
        assert!((t - 1e-3).abs() < 1e-12);
        assert!((n - Vec3::Y).length() < 1e-9);
    }

    #[test]
    fn degenerate_shapes_are_recognised() {
        assert!(
            Shape::Parallelogram {
                corner: Vec3::ZERO,
                u: Vec3::X,
                v: 2.0 * Vec3::X
            }
            .is_degenerate()
        );
        assert!(
            Shape::Triangle {
                p0: Vec3::ZERO,
                e1: Vec3::ZERO,
                e2: Vec3::Y
            }
            .is_degenerate()
        );
        assert!(
            Shape::Sphere {
                center: Vec3::ZERO,
                radius: 0.0
            }
            .is_degenerate()
        );
        assert!(
            !Shape::Parallelogram {
                corner: Vec3::ZERO,
                u: 1e-6 * Vec3::X,
                v: 1e-6 * Vec3::Y
            }
            .is_degenerate()
        );
    }
}
