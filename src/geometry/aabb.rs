//! Axis-aligned bounding boxes and the slab test used by the BVH.

use super::Vec3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f64::INFINITY),
        max: Vec3::splat(f64::NEG_INFINITY),
    };

    pub fn from_points(points: &[Vec3]) -> Self {
        points.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))
    }

    pub fn grow(self, p: Vec3) -> Self {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    pub fn union(self, other: Aabb) -> Self {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    pub fn centroid(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    pub fn surface_area(&self) -> f64 {
        let d = (self.max - self.min).max(Vec3::ZERO);
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }

    /// Entry distance of a ray into the box within `[0, t_max]`, with `inv_dir = 1 / direction`.
    ///
    /// NaN from 0 * inf (a ray in the plane of a slab) is dropped by `min`/`max`, which return
    /// the non-NaN operand, so such rays are treated as inside that slab.
    #[inline]
    pub fn entry(&self, origin: Vec3, inv_dir: Vec3, t_max: f64) -> Option<f64> {
        let t0 = (self.min - origin) * inv_dir;
        let t1 = (self.max - origin) * inv_dir;
        let near = t0.min(t1).max_element().max(0.0);
        let far = t0.max(t1).min_element().min(t_max);
        // Widen by a few ulps so that boxes of flat primitives (zero thickness) are not missed.
        if near <= far * (1.0 + 4.0 * f64::EPSILON) {
            Some(near)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slab_test_finds_entry_and_misses() {
        let b = Aabb {
            min: Vec3::new(1.0, -1.0, -1.0),
            max: Vec3::new(2.0, 1.0, 1.0),
        };
        let inv = Vec3::new(1.0, f64::INFINITY, f64::INFINITY);
        assert_eq!(b.entry(Vec3::ZERO, inv, 10.0), Some(1.0));
        assert_eq!(b.entry(Vec3::ZERO, inv, 0.5), None);
        assert_eq!(b.entry(Vec3::new(0.0, 2.0, 0.0), inv, 10.0), None);
        let flat = Aabb {
            min: Vec3::new(1.0, -1.0, 0.0),
            max: Vec3::new(2.0, 1.0, 0.0),
        };
        let down = Vec3::new(0.0, 0.0, -1.0);
        assert!(
            flat.entry(Vec3::new(1.5, 0.0, 1.0), down.recip(), 10.0)
                .is_some()
        );
    }
}
