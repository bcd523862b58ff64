//! Four bounding boxes tested against one ray together, in f32 lanes, never missing a box the
//! exact (real-number) slab test would enter.
//!
//! The wide BVH's inner nodes keep their children's boxes here as structure-of-arrays, so that
//! one ray meets four boxes in a handful of 4-lane operations. f32 halves the bytes and doubles
//! the lanes of f64; its coarser rounding is made safe rather than small:
//! - each box is rounded outward to f32 (minimum down, maximum up) when the tree is built;
//! - each ray's origin is moved, per axis, by a pad larger than its rounding to f32, towards
//!   the inside of every box (`pad` below), so the f32 origin is never on the wrong side;
//! - the remaining roundings (one subtraction, one product, one reciprocal) are relative, and
//!   the entry test accepts an exit up to `EXIT_SLACK` earlier than the entry.
//!
//! A box may therefore be entered that the exact test would miss (a few f32 ulps of grazing):
//! that costs a primitive test, never a hit. Entry distances are lower bounds to within the same
//! relative slack, which is all the traversal's ordering and its pop-time test need.

use super::{Aabb, Ray};
use glam::Vec4;

/// The exit distance is stretched by this factor before it is compared with the entry. The
/// entry and the exit each carry at most about three f32 roundings (relative 2^-24 each; the
/// distance limit, rounded to nearest f32, one), so the exact test's `entry <= exit` implies
/// the computed `entry <= exit * (1 + 6 * 2^-24)`; 2^-20 leaves room for the product by this
/// factor itself. The traversal's pop-time test `entry <= limit * EXIT_SLACK` is covered alike.
pub const EXIT_SLACK: f32 = 1.0 + 1.0 / (1u32 << 20) as f32;

/// Four boxes, one per lane; unused lanes are masked off.
#[derive(Debug, Clone, Copy)]
pub struct Box4 {
    min: [Vec4; 3],
    max: [Vec4; 3],
    /// Bit `k` set for a lane that holds a box.
    lanes: u32,
}

impl Box4 {
    /// Up to four boxes, rounded outward to f32.
    pub fn new(boxes: &[Aabb]) -> Box4 {
        assert!(boxes.len() <= 4, "a Box4 holds at most four boxes");
        // Unused lanes hold zeros: finite, so they add no NaN, and masked off anyway.
        let mut min = [[0.0f32; 4]; 3];
        let mut max = [[0.0f32; 4]; 3];
        for (lane, b) in boxes.iter().enumerate() {
            for axis in 0..3 {
                min[axis][lane] = f32_at_most(b.min[axis]);
                max[axis][lane] = f32_at_least(b.max[axis]);
            }
        }
        Box4 {
            min: min.map(Vec4::from_array),
            max: max.map(Vec4::from_array),
            lanes: (1u32 << boxes.len()) - 1,
        }
    }

    /// Which lanes the ray enters within `[0, limit]` (bit `k` for lane `k`) and, lane by lane,
    /// the distance at which it enters (meaningful only for the lanes entered).
    #[inline]
    pub fn entries(&self, ray: &RayF32, limit: f32) -> (u32, Vec4) {
        let mut near = Vec4::ZERO;
        let mut far = Vec4::splat(limit);
        for axis in 0..3 {
            let t_min = (self.min[axis] - ray.origin_for_min[axis]) * ray.inv_dir[axis];
            let t_max = (self.max[axis] - ray.origin_for_max[axis]) * ray.inv_dir[axis];
            // The reciprocals are finite (see RayF32) and so are the planes, so no lane is NaN
            // here (an origin beyond f32's range aside).
            near = near.max(t_min.min(t_max));
            far = far.min(t_min.max(t_max));
        }
        (near.cmple(far * EXIT_SLACK).bitmask() & self.lanes, near)
    }
}

/// A ray prepared for `Box4::entries`: per axis, the f32 origins to subtract from the boxes'
/// minima and maxima, and the f32 reciprocal of the direction, each splatted across the lanes.
#[derive(Debug, Clone, Copy)]
pub struct RayF32 {
    origin_for_min: [Vec4; 3],
    origin_for_max: [Vec4; 3],
    inv_dir: [Vec4; 3],
}

impl RayF32 {
    pub fn new(ray: &Ray) -> RayF32 {
        let mut origin_for_min = [Vec4::ZERO; 3];
        let mut origin_for_max = [Vec4::ZERO; 3];
        let mut inv_dir = [Vec4::ZERO; 3];
        for axis in 0..3 {
            let o = ray.origin[axis];
            // Rounding `o` to f32 moves it by at most |o| 2^-24; moving it by 2^-22 |o| first
            // (plus a floor for an origin at zero) keeps the rounded origin on the inside of the
            // padded plane: the minima are met as if a little lower, the maxima a little higher.
            let pad = (o.abs() + 1e-30) * (1.0 / (1u64 << 22) as f64);
            origin_for_min[axis] = Vec4::splat((o + pad) as f32);
            origin_for_max[axis] = Vec4::splat((o - pad) as f32);
            // A direction component of 0 (or below 2^-128) would give an infinite reciprocal and
            // 0 * inf = NaN on a plane through the origin; the largest finite f32 instead keeps
            // every product ordered. It understates exit distances only for rays whose origin
            // lies within 1e-30 m of a padded plane they run along, and then by no less than
            // 1e-30 * f32::MAX = 3e8 m.
            let inv = (1.0 / ray.direction[axis]).clamp(f32::MIN as f64, f32::MAX as f64);
            inv_dir[axis] = Vec4::splat(inv as f32);
        }
        RayF32 {
            origin_for_min,
            origin_for_max,
            inv_dir,
        }
    }
}

/// The largest f32 not above `x` (`x` itself when it is one).
pub fn f32_at_most(x: f64) -> f32 {
    let r = x as f32;
    if (r as f64) > x { r.next_down() } else { r }
}

/// The smallest f32 not below `x`.
pub(crate) fn f32_at_least(x: f64) -> f32 {
    let r = x as f32;
    if (r as f64) < x { r.next_up() } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec3;

    #[test]
    fn outward_rounding_brackets_the_value() {
        for x in [0.1, -0.1, 1.0, 1e-40, -3.3e5, 1234.5678, f64::INFINITY] {
            assert!(
                (f32_at_most(x) as f64) <= x && (f32_at_least(x) as f64) >= x,
                "{x}"
            );
            assert!(
                f32_at_most(x).next_up() as f64 > x || x.is_infinite(),
                "{x}: not tight"
            );
        }
    }

    /// Every box the exact slab test enters (computed in f64 far from its tolerance: only boxes
    /// entered with a real margin are required) is entered by the f32 test, with an entry no
    /// farther than the exact one beyond rounding; and flat boxes met by rays grazing their
    /// plane or edges, where the margin is zero, are entered too.
    #[test]
    fn no_box_the_exact_test_enters_is_missed() {
        let mut next = crate::geometry::test_stream::uniforms(7);
        let mut entered = 0;
        for k in 0..50_000 {
            let scale = [1e-3, 1.0, 1e3][k % 3];
            let mut boxes = Vec::new();
            for _ in 0..4 {
                let a = Vec3::new(next(), next(), next()) * 2.0 - Vec3::ONE;
                let mut b = a + Vec3::new(next(), next(), next()) * 0.5;
                // Flat boxes, as a wall's or a floor's.
                if next() < 0.3 {
                    b.z = a.z;
                }
                boxes.push(Aabb {
                    min: a * scale,
                    max: b * scale,
                });
            }
            let quad = Box4::new(&boxes);
            let target = boxes[k % 4];
            let o = (Vec3::new(next(), next(), next()) * 6.0 - Vec3::splat(3.0)) * scale;
            // Aim inside the target box (or onto its faces and edges, with coordinates clamped to
            // them) so that grazing rays come often.
            let u = Vec3::new(next() * 1.4 - 0.2, next() * 1.4 - 0.2, next() * 1.4 - 0.2);
            let aim = (target.min + (target.max - target.min) * u).clamp(target.min, target.max);
            let mut d = (aim - o).normalize();
            if k % 7 == 0 {
                // Axis-parallel rays: reciprocals of zero.
                d = Vec3::new(0.0, 0.0, if d.z >= 0.0 { 1.0 } else { -1.0 });
            }
            let ray = Ray::new(o, d);
            let prepared = RayF32::new(&ray);
            let limit = if k % 5 == 0 {
                (aim - o).length()
            } else {
                f64::INFINITY
            };
            let (mask, near) = quad.entries(&prepared, f32_at_least(limit));
            for (lane, b) in boxes.iter().enumerate() {
                // Exact-enough reference in f64 with the clip distances of each axis.
                let (mut lo, mut hi) = (0.0f64, limit);
                for axis in 0..3 {
                    if d[axis] == 0.0 {
                        if o[axis] < b.min[axis] || o[axis] > b.max[axis] {
                            hi = -1.0;
                        }
                        continue;
                    }
                    let t0 = (b.min[axis] - o[axis]) / d[axis];
                    let t1 = (b.max[axis] - o[axis]) / d[axis];
                    lo = lo.max(t0.min(t1));
                    hi = hi.min(t0.max(t1));
                }
                // Entered with a margin of more than f64 rounding, or the aimed-at point lies in
                // the box (then it is on the ray at a distance within the limit).
                let aimed = lane == k % 4 && d == (aim - o).normalize();
                if lo <= hi * (1.0 - 1e-12) || aimed {
                    assert!(
                        mask & (1 << lane) != 0,
                        "lane {lane} missed: box {b:?}, ray {o:?} -> {d:?}, limit {limit}"
                    );
                    assert!(
                        near[lane] as f64 <= lo * (1.0 + 1e-6) + 1e-30,
                        "entry {} past the exact {lo}",
                        near[lane]
                    );
                    entered += 1;
                }
            }
        }
        assert!(
            entered > 20_000,
            "too few boxes entered to tell ({entered})"
        );
    }

    #[test]
    fn empty_lanes_and_boxes_behind_are_not_entered() {
        let b = Aabb {
            min: Vec3::new(1.0, -1.0, -1.0),
            max: Vec3::new(2.0, 1.0, 1.0),
        };
        let quad = Box4::new(&[b]);
        let toward = RayF32::new(&Ray::new(Vec3::ZERO, Vec3::X));
        let (mask, near) = quad.entries(&toward, f32::INFINITY);
        assert_eq!(mask, 0b0001);
        assert!((near[0] - 1.0).abs() <= 1e-6);
        assert_eq!(
            quad.entries(&toward, 0.5).0,
            0,
            "the box starts past the limit"
        );
        let away = RayF32::new(&Ray::new(Vec3::ZERO, -Vec3::X));
        assert_eq!(quad.entries(&away, f32::INFINITY).0, 0);
        let beside = RayF32::new(&Ray::new(Vec3::new(0.0, 1.5, 0.0), Vec3::X));
        assert_eq!(quad.entries(&beside, f32::INFINITY).0, 0);
    }
}
