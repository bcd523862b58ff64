//! A bounding-volume hierarchy over primitives, built with binned SAH, for closest and any hits.

use super::intersector::Intersector;
use super::{Aabb, Hit, Primitive, Ray, Vec3};
use arrayvec::ArrayVec;

/// A node of this many primitives or fewer is always a leaf.
const LEAF_SIZE: usize = 4;
/// The surface-area heuristic may keep up to this many in a leaf when splitting costs more
/// than testing them all (a closed room's walls: every child box holds the ray).
const MAX_LEAF_SIZE: usize = 16;
/// Cost of visiting an inner node (two slab tests) in units of one primitive test, as the
/// surface-area heuristic weighs them; callgrind on the Cornell box put them about level.
const TRAVERSAL_COST: f64 = 1.0;
const BINS: usize = 12;
const MAX_SAH_DEPTH: usize = 48;
/// Deepest possible tree: MAX_SAH_DEPTH levels of SAH, then halving of up to 2^32 primitives.
const STACK_SIZE: usize = MAX_SAH_DEPTH + 34;

#[derive(Debug, Clone, Copy)]
struct Node {
    bounds: Aabb,
    /// Leaf: index of the first primitive in `order`. Inner: index of the second child
    /// (the first child directly follows its parent).
    offset: u32,
    /// Number of primitives in a leaf; 0 for an inner node.
    count: u32,
}

/// The hierarchy over a fixed set of primitives (the world owns the primitives).
#[derive(Debug, Clone, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Primitive indices in leaf order.
    order: Vec<u32>,
    /// The ray test of `order[k]` at `k`: a leaf's tests lie side by side.
    tests: Vec<Intersector>,
}

impl Bvh {
    /// Build over `primitives[i]` for every `i` in `members`.
    pub fn build(primitives: &[Primitive], members: Vec<u32>) -> Self {
        let mut bvh = Bvh {
            nodes: Vec::new(),
            order: members,
            tests: Vec::new(),
        };
        if bvh.order.is_empty() {
            return bvh;
        }
        let bounds: Vec<Aabb> = primitives.iter().map(|p| p.shape.bounds()).collect();
        let len = bvh.order.len();
        bvh.build_node(&bounds, 0, len, 0);
        bvh.tests = bvh
            .order
            .iter()
            .map(|&p| Intersector::new(&primitives[p as usize].shape))
            .collect();
        bvh
    }

    fn build_node(&mut self, bounds: &[Aabb], start: usize, end: usize, depth: usize) -> usize {
        let index = self.nodes.len();
        let node_bounds = self.order[start..end]
            .iter()
            .fold(Aabb::EMPTY, |b, &i| b.union(bounds[i as usize]));
        self.nodes.push(Node {
            bounds: node_bounds,
            offset: start as u32,
            count: (end - start) as u32,
        });
        if end - start <= LEAF_SIZE {
            return index;
        }
        // Past MAX_SAH_DEPTH, halve the list: SAH on adversarial input can peel one primitive per
        // level, and the traversal stack is fixed-size.
        let mid = if depth >= MAX_SAH_DEPTH {
            (start + end) / 2
        } else {
            match self.split(bounds, start, end, node_bounds) {
                // Testing every primitive of a small node is cheaper than the best split.
                Some((_, cost)) if end - start <= MAX_LEAF_SIZE && cost >= (end - start) as f64 => {
                    return index;
                }
                Some((mid, _)) => mid,
                None => return index,
            }
        };
        self.build_node(bounds, start, mid, depth + 1);
        let right = self.build_node(bounds, mid, end, depth + 1);
        self.nodes[index].offset = right as u32;
        self.nodes[index].count = 0;
        index
    }

    /// Partition `order[start..end]` by the cheapest binned SAH split and say what it costs
    /// (expected primitive tests of a ray through `node`, the traversal included; infinite for
    /// the halving of a node SAH cannot split); `None` keeps a leaf.
    fn split(
        &mut self,
        bounds: &[Aabb],
        start: usize,
        end: usize,
        node: Aabb,
    ) -> Option<(usize, f64)> {
        let centroids = self.order[start..end]
            .iter()
            .fold(Aabb::EMPTY, |b, &i| b.grow(bounds[i as usize].centroid()));
        let extent = centroids.max - centroids.min;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let lo = centroids.min[axis];
        let span = extent[axis];
        if !(span > 0.0) {
            // All centroids coincide: split the list in half so leaves stay small.
            return Some(((start + end) / 2, f64::INFINITY));
        }
        let bin_of = |c: Vec3| (((c[axis] - lo) / span * BINS as f64) as usize).min(BINS - 1);
        let mut bin_bounds = [Aabb::EMPTY; BINS];
        let mut bin_counts = [0usize; BINS];
        for &i in &self.order[start..end] {
            let b = bin_of(bounds[i as usize].centroid());
            bin_bounds[b] = bin_bounds[b].union(bounds[i as usize]);
            bin_counts[b] += 1;
        }
        let mut best = (f64::INFINITY, 0);
        for split in 1..BINS {
            let (mut left, mut right) = (Aabb::EMPTY, Aabb::EMPTY);
            let (mut nl, mut nr) = (0, 0);
            for b in 0..split {
                left = left.union(bin_bounds[b]);
                nl += bin_counts[b];
            }
            for b in split..BINS {
                right = right.union(bin_bounds[b]);
                nr += bin_counts[b];
            }
            if nl == 0 || nr == 0 {
                continue;
            }
            let cost = left.surface_area() * nl as f64 + right.surface_area() * nr as f64;
            if cost < best.0 {
                best = (cost, split);
            }
        }
        if !best.0.is_finite() {
            return Some(((start + end) / 2, f64::INFINITY));
        }
        let slice = &mut self.order[start..end];
        let mut mid = 0;
        for k in 0..slice.len() {
            if bin_of(bounds[slice[k] as usize].centroid()) < best.1 {
                slice.swap(k, mid);
                mid += 1;
            }
        }
        // A flat node (zero area) gives NaN here, which no leaf test accepts: it is split.
        Some((start + mid, TRAVERSAL_COST + best.0 / node.surface_area()))
    }

    /// Nearest hit with `t` in `(t_min, t_max)`.
    pub fn closest(
        &self,
        primitives: &[Primitive],
        ray: &Ray,
        t_min: f64,
        t_max: f64,
    ) -> Option<Hit> {
        let mut best: Option<(f64, u32)> = None;
        let mut limit = t_max;
        self.traverse(
            ray,
            |first, count, _| {
                for k in first..first + count {
                    if let Some(t) = self.tests[k].distance(ray, t_min, limit) {
                        limit = t;
                        best = Some((t, self.order[k]));
                    }
                }
                (limit, false)
            },
            t_max,
        );
        best.map(|(t, p)| Hit {
            t,
            normal: primitives[p as usize].shape.normal_at(ray.at(t)),
            primitive: p,
        })
    }

    /// True if anything lies strictly between `t_min` and `t_max` along the ray.
    pub fn occluded(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        let mut hit = false;
        self.traverse(
            ray,
            |first, count, limit| {
                hit = self.tests[first..first + count]
                    .iter()
                    .any(|test| test.distance(ray, t_min, limit).is_some());
                (limit, hit)
            },
            t_max,
        );
        hit
    }

    /// Visit leaves front to back. `visit(first, count, limit)` returns the new distance limit and
    /// whether to stop.
    fn traverse(
        &self,
        ray: &Ray,
        mut visit: impl FnMut(usize, usize, f64) -> (f64, bool),
        t_max: f64,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_dir = ray.direction.recip();
        let mut limit = t_max;
        // A node is pushed with the distance at which the ray enters it, so that when it is
        // popped the test against the shrunken limit is one comparison, not a second slab
        // test; the slack is the slab test's own (flat boxes). The stack is not zeroed for
        // every ray (an ArrayVec): on a two-primitive scene that was a tenth of a ray's cost.
        let slack = 1.0 + 4.0 * f64::EPSILON;
        let Some(root_entry) = self.nodes[0].bounds.entry(ray.origin, inv_dir, limit) else {
            return;
        };
        let mut stack: ArrayVec<(u32, f64), { STACK_SIZE + 2 }> = ArrayVec::new();
        stack.push((0, root_entry));
        while let Some((index, entry)) = stack.pop() {
            if !(entry <= limit * slack) {
                continue;
            }
            let node = self.nodes[index as usize];
            if node.count > 0 {
                let (new_limit, stop) = visit(node.offset as usize, node.count as usize, limit);
                limit = new_limit;
                if stop {
                    return;
                }
                continue;
            }
            let first = index + 1;
            let second = node.offset;
            // Push the farther child first so the nearer one is visited first.
            let d1 = self.nodes[first as usize]
                .bounds
                .entry(ray.origin, inv_dir, limit);
            let d2 = self.nodes[second as usize]
                .bounds
                .entry(ray.origin, inv_dir, limit);
            match (d1, d2) {
                (Some(a), Some(b)) => {
                    let (near, far) = if a <= b {
                        ((first, a), (second, b))
                    } else {
                        ((second, b), (first, a))
                    };
                    stack.push(far);
                    stack.push(near);
                }
                (Some(a), None) => stack.push((first, a)),
                (None, Some(b)) => stack.push((second, b)),
                (None, None) => {}
            }
        }
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;

    /// Brute force and the BVH must agree on the nearest hit for random rays through random
    /// triangles: the BVH is an acceleration, never a change of answer.
    #[test]
    fn bvh_agrees_with_brute_force() {
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64) / (1u64 << 53) as f64
        };
        let mut prims = Vec::new();
        for _ in 0..500 {
            let p0 = Vec3::new(next(), next(), next()) * 10.0;
            let e1 = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5);
            let e2 = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5);
            prims.push(Primitive {
                shape: Shape::Triangle { p0, e1, e2 },
                material: 0,
                emitter: None,
            });
        }
        prims.push(Primitive {
            shape: Shape::Sphere {
                center: Vec3::splat(5.0),
                radius: 0.7,
            },
            material: 0,
            emitter: None,
        });
        let bvh = Bvh::build(&prims, (0..prims.len() as u32).collect());
        let mut hits = 0;
        for _ in 0..2000 {
            let o = Vec3::new(next(), next(), next()) * 12.0 - Vec3::splat(1.0);
            let d = (Vec3::new(next(), next(), next()) - Vec3::splat(0.5)).normalize();
            let ray = Ray::new(o, d);
            let brute = prims
                .iter()
                .enumerate()
                .filter_map(|(i, p)| {
                    p.shape
                        .intersect(&ray, 0.0, f64::INFINITY)
                        .map(|(t, _)| (t, i as u32))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let fast = bvh
                .closest(&prims, &ray, 0.0, f64::INFINITY)
                .map(|h| (h.t, h.primitive));
            // The BVH's prepared tests are another formula than the shapes' own (see
            // intersector): the same primitive, the distance to rounding.
            match (brute, fast) {
                (Some((a, i)), Some((b, j))) => {
                    assert_eq!(i, j);
                    assert!((a - b).abs() <= 1e-12 * a.max(1.0), "{a} vs {b}");
                }
                (a, b) => assert_eq!(a, b),
            }
            assert_eq!(bvh.occluded(&ray, 0.0, f64::INFINITY), brute.is_some());
            hits += brute.is_some() as usize;
        }
        assert!(
            hits > 100,
            "the test rays should hit something often ({hits})"
        );
    }
}
