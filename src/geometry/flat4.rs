//! Four flat primitives' ray tests side by side (structure of arrays), for the BVH's leaves.
//!
//! The formulas are the prepared test's (see intersector), operation for operation in the same
//! order, so a lane gives the same distance to the bit as `Intersector::distance`. The plane
//! half of the test (where the ray meets each plane, and whether that is in range) runs for the
//! four lanes at once in vector registers (see f64x4); the edge half only for the lanes that
//! pass it, one by one, as most planes are met out of range. A lane that holds no flat primitive
//! (an unused one, or a sphere tested aside) has a zero normal: its distance is 0 / 0, NaN,
//! which the range test refuses.

use super::f64x4::F64x4;
use super::{Intersector, Ray, Vec3};

const LANES: usize = 4;

/// Up to four triangles or parallelograms.
#[derive(Debug, Clone, Copy)]
pub struct Flat4 {
    /// Per axis, a lane per primitive: as `Intersector::Flat`'s fields.
    origin: [F64x4; 3],
    normal: [F64x4; 3],
    /// Each lane's edge test, for the lanes whose plane is met in range.
    edges: [Edges; LANES],
}

/// One lane's edge test (see `Intersector::Flat`).
#[derive(Debug, Clone, Copy)]
struct Edges {
    origin: Vec3,
    dual_u: Vec3,
    dual_v: Vec3,
    triangle: bool,
}

impl Flat4 {
    /// Lane `k` from `tests[k]` when it is flat; other lanes never hit.
    pub fn new(tests: &[Intersector]) -> Flat4 {
        assert!(tests.len() <= LANES, "a Flat4 holds at most four tests");
        let mut origin = [[0.0; LANES]; 3];
        let mut normal = [[0.0; LANES]; 3];
        let mut edges = [Edges {
            origin: Vec3::ZERO,
            dual_u: Vec3::ZERO,
            dual_v: Vec3::ZERO,
            triangle: true,
        }; LANES];
        for (lane, test) in tests.iter().enumerate() {
            if let Intersector::Flat {
                origin: o,
                normal: n,
                dual_u,
                dual_v,
                triangle,
            } = *test
            {
                for axis in 0..3 {
                    origin[axis][lane] = o[axis];
                    normal[axis][lane] = n[axis];
                }
                edges[lane] = Edges {
                    origin: o,
                    dual_u,
                    dual_v,
                    triangle,
                };
            }
        }
        Flat4 {
            origin: origin.map(F64x4::from_array),
            normal: normal.map(F64x4::from_array),
            edges,
        }
    }

    /// Per lane, the distance at which the ray meets the lane's plane and whether that is in
    /// `(t_min, t_max)` (bit `k` of the mask for lane `k`): the cheap half of the test, for all
    /// four lanes at once. Most planes are met out of range (behind, or past a nearer hit).
    #[inline]
    pub fn plane_distances(&self, ray: &Ray, t_min: f64, t_max: f64) -> (u32, [f64; LANES]) {
        let d = ray.direction.to_array().map(F64x4::splat);
        let o = ray.origin.to_array().map(F64x4::splat);
        // Relative to the shape, so that kilometre offsets do not cancel in n . o.
        let to = [
            self.origin[0] - o[0],
            self.origin[1] - o[1],
            self.origin[2] - o[2],
        ];
        let n = &self.normal;
        let num = n[0] * to[0] + n[1] * to[1] + n[2] * to[2];
        let den = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
        let t = num / den;
        let in_range = t.gt(F64x4::splat(t_min)) & t.lt(F64x4::splat(t_max));
        (in_range.bits(), t.to_array())
    }

    /// Whether the point at distance `t` (lane `lane`'s plane distance) lies inside that lane's
    /// shape: the other half of the test.
    #[inline]
    pub fn inside(&self, lane: usize, ray: &Ray, t: f64) -> bool {
        let e = &self.edges[lane];
        let rel = ray.direction * t - (e.origin - ray.origin);
        let a = rel.dot(e.dual_u);
        let b = rel.dot(e.dual_v);
        if e.triangle {
            a >= 0.0 && b >= 0.0 && a + b <= 1.0
        } else {
            (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b)
        }
    }

    /// Whether any lane is hit in `(t_min, t_max)`.
    #[inline]
    pub fn any_hit(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        let (mut planes, t) = self.plane_distances(ray, t_min, t_max);
        while planes != 0 {
            let lane = planes.trailing_zeros() as usize;
            planes &= planes - 1;
            if self.inside(lane, ray, t[lane]) {
                return true;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;

    /// Per lane, the distance to the hit in `(t_min, t_max)` and whether there is one: the two
    /// halves put together as the BVH does.
    fn distances(group: &Flat4, ray: &Ray, t_min: f64, t_max: f64) -> (u32, [f64; LANES]) {
        let (mut planes, t) = group.plane_distances(ray, t_min, t_max);
        let mut hits = 0;
        while planes != 0 {
            let lane = planes.trailing_zeros() as usize;
            planes &= planes - 1;
            if group.inside(lane, ray, t[lane]) {
                hits |= 1 << lane;
            }
        }
        (hits, t)
    }

    /// Lane by lane the group gives what the prepared test gives, to the bit, for triangles and
    /// parallelograms mixed in a group, rays aimed near and across their edges, a limit that cuts
    /// some hits off, and unused lanes that never hit.
    #[test]
    fn each_lane_is_the_prepared_test() {
        let mut next = crate::geometry::test_stream::uniforms(5);
        let (mut hits, mut misses) = (0, 0);
        for k in 0..20_000 {
            let used = 1 + k % LANES;
            let shapes: Vec<Shape> = (0..used)
                .map(|lane| {
                    let p0 = Vec3::new(next(), next(), next()) * 2.0 - Vec3::ONE;
                    let e1 = Vec3::new(next(), next(), next()) - Vec3::splat(0.5);
                    let e2 = Vec3::new(next(), next(), next()) - Vec3::splat(0.5);
                    if (k + lane) % 2 == 0 {
                        Shape::Triangle { p0, e1, e2 }
                    } else {
                        Shape::Parallelogram {
                            corner: p0,
                            u: e1,
                            v: e2,
                        }
                    }
                })
                .collect();
            let tests: Vec<Intersector> = shapes.iter().map(Intersector::new).collect();
            let group = Flat4::new(&tests);
            let o = Vec3::new(next(), next(), next()) * 6.0 - Vec3::splat(3.0);
            let (p0, e1, e2) = match shapes[k % used] {
                Shape::Triangle { p0, e1, e2 } => (p0, e1, e2),
                Shape::Parallelogram { corner, u, v } => (corner, u, v),
                Shape::Sphere { .. } => unreachable!(),
            };
            let aim = p0 + e1 * (1.4 * next() - 0.2) + e2 * (1.4 * next() - 0.2);
            let ray = Ray::new(o, (aim - o).normalize());
            let t_max = if k % 3 == 0 {
                3.0 * next()
            } else {
                f64::INFINITY
            };
            let (mask, t) = distances(&group, &ray, 0.0, t_max);
            assert_eq!(group.any_hit(&ray, 0.0, t_max), mask != 0);
            for lane in 0..LANES {
                let expected = tests.get(lane).and_then(|x| x.distance(&ray, 0.0, t_max));
                let got = (mask & (1 << lane) != 0).then_some(t[lane]);
                assert_eq!(
                    expected.map(f64::to_bits),
                    got.map(f64::to_bits),
                    "case {k}, lane {lane}"
                );
                match expected {
                    Some(_) => hits += 1,
                    None => misses += 1,
                }
            }
        }
        assert!(hits > 3000 && misses > 5000, "{hits} hits, {misses} misses");
    }

    #[test]
    fn spheres_and_unused_lanes_never_hit() {
        let sphere = Intersector::new(&Shape::Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
        });
        let group = Flat4::new(&[sphere]);
        let ray = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        assert_eq!(distances(&group, &ray, 0.0, f64::INFINITY).0, 0);
        assert!(!group.any_hit(&ray, 0.0, f64::INFINITY));
    }
}
