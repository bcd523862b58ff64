//! Ray tests prepared once per primitive for the BVH's leaves: what a shape's test needs that
//! does not depend on the ray (a flat shape's plane normal and the dual vectors of its edges)
//! is worked out when the BVH is built, so a ray pays for the plane test first and for the
//! edge test only when the plane is hit inside the distance still open.

use super::{Ray, Shape, Vec3};

/// One primitive's ray test.
#[derive(Debug, Clone, Copy)]
pub enum Intersector {
    /// A triangle or parallelogram: points `origin + a u + b v`.
    Flat {
        origin: Vec3,
        /// `u x v`, not normalised (only its direction and the sign of `normal . d` matter).
        normal: Vec3,
        /// Dual vectors of the edges: for a point `p` of the plane, `a = (p - origin) . dual_u`
        /// and `b = (p - origin) . dual_v`.
        dual_u: Vec3,
        dual_v: Vec3,
        /// Triangle (`a, b >= 0`, `a + b <= 1`) or parallelogram (`a, b` in [0, 1]).
        triangle: bool,
    },
    /// Spheres keep the shape's own test.
    Other(Shape),
}

impl Intersector {
    pub fn new(shape: &Shape) -> Intersector {
        let (origin, u, v, triangle) = match *shape {
            Shape::Triangle { p0, e1, e2 } => (p0, e1, e2, true),
            Shape::Parallelogram { corner, u, v } => (corner, u, v, false),
            Shape::Sphere { .. } => return Intersector::Other(*shape),
        };
        let normal = u.cross(v);
        let n2 = normal.length_squared();
        // Degenerate shapes (no area) are refused when a scene is built; one that slips through
        // gets dual vectors of NaN, and NaN fails every comparison below: never hit.
        Intersector::Flat {
            origin,
            normal,
            dual_u: v.cross(normal) / n2,
            dual_v: normal.cross(u) / n2,
            triangle,
        }
    }

    /// Distance to the intersection in `(t_min, t_max)`, if any.
    #[inline]
    pub fn distance(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
        match *self {
            Intersector::Flat {
                origin,
                normal,
                dual_u,
                dual_v,
                triangle,
            } => {
                // Relative to the shape, so that kilometre offsets do not cancel in n . o.
                let to_shape = origin - ray.origin;
                // A ray parallel to the plane gives 0 / 0 or x / 0: NaN or an infinity, which
                // the range test refuses.
                let t = normal.dot(to_shape) / normal.dot(ray.direction);
                if !(t > t_min && t < t_max) {
                    return None;
                }
                let rel = ray.direction * t - to_shape;
                let a = rel.dot(dual_u);
                let b = rel.dot(dual_v);
                let inside = if triangle {
                    a >= 0.0 && b >= 0.0 && a + b <= 1.0
                } else {
                    (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b)
                };
                inside.then_some(t)
            }
            Intersector::Other(shape) => shape.distance(ray, t_min, t_max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The prepared test and the shape's own (Möller-Trumbore, an independent formula) agree on
    /// hit or miss and on the distance, for random rays through random triangles and
    /// parallelograms, away from the edges where rounding may decide either way.
    #[test]
    fn the_prepared_test_agrees_with_the_shape_s_own() {
        let mut next = crate::geometry::test_stream::uniforms(99);
        let (mut hits, mut misses) = (0, 0);
        for k in 0..20_000 {
            let p0 = Vec3::new(next(), next(), next()) * 4.0 - Vec3::splat(2.0);
            let e1 = Vec3::new(next(), next(), next()) - Vec3::splat(0.5);
            let e2 = Vec3::new(next(), next(), next()) - Vec3::splat(0.5);
            let shape = if k % 2 == 0 {
                Shape::Triangle { p0, e1, e2 }
            } else {
                Shape::Parallelogram {
                    corner: p0,
                    u: e1,
                    v: e2,
                }
            };
            let o = Vec3::new(next(), next(), next()) * 6.0 - Vec3::splat(3.0);
            // Aimed at the shape's plane near the shape, so that hits and misses both come.
            let aim = p0 + e1 * (1.4 * next() - 0.2) + e2 * (1.4 * next() - 0.2);
            let ray = Ray::new(o, (aim - o).normalize());
            let prepared = Intersector::new(&shape).distance(&ray, 0.0, f64::INFINITY);
            let own = shape.distance(&ray, 0.0, f64::INFINITY);
            match (prepared, own) {
                (Some(a), Some(b)) => {
                    assert!((a - b).abs() <= 1e-12 * b.max(1.0), "{a} vs {b}");
                    hits += 1;
                }
                (None, None) => misses += 1,
                _ => {
                    // Only a ray through an edge may be decided differently: check it is one.
                    let t = prepared.or(own).unwrap();
                    let p = ray.at(t) - p0;
                    let (a, b) = match Intersector::new(&shape) {
                        Intersector::Flat { dual_u, dual_v, .. } => (p.dot(dual_u), p.dot(dual_v)),
                        Intersector::Other(_) => unreachable!(),
                    };
                    let edge = [a, b, 1.0 - a, 1.0 - b, 1.0 - a - b]
                        .iter()
                        .map(|x| x.abs())
                        .fold(f64::INFINITY, f64::min);
                    assert!(edge < 1e-9, "disagreement away from an edge: {a}, {b}");
                }
            }
        }
        assert!(hits > 1000 && misses > 1000, "{hits} hits, {misses} misses");
    }

    #[test]
    fn kilometre_offsets_keep_the_distance() {
        let shape = Shape::Parallelogram {
            corner: Vec3::new(1000.0, -0.5, -0.5),
            u: Vec3::Y,
            v: Vec3::Z,
        };
        let ray = Ray::new(Vec3::new(0.0, 0.1, 0.2), Vec3::X);
        let t = Intersector::new(&shape)
            .distance(&ray, 0.0, f64::INFINITY)
            .unwrap();
        assert_eq!(t, 1000.0);
        assert!(
            Intersector::new(&shape)
                .distance(&ray, 0.0, 999.0)
                .is_none()
        );
        let parallel = Ray::new(Vec3::new(1000.0, -1.0, 0.0), Vec3::Y);
        assert!(
            Intersector::new(&shape)
                .distance(&parallel, 0.0, f64::INFINITY)
                .is_none()
        );
    }
}
