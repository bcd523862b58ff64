//! A bounding-volume hierarchy over primitives, built with binned SAH and collapsed to a 4-wide
//! tree, for closest and any hits.

use super::box4::{Box4, EXIT_SLACK, RayF32};
use super::flat4::Flat4;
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

/// The hierarchy over a fixed set of primitives (the world owns the primitives): a 4-wide tree
/// whose inner nodes test their children's boxes together (see box4), made by collapsing a
/// binary SAH tree, each wide node taking the place of up to three levels of binary ones.
#[derive(Debug, Clone, Default)]
pub struct Bvh {
    /// The root first; empty for no primitives.
    wide: Vec<WideNode>,
    /// The leaves' primitives in groups of four: a leaf is a run of groups.
    groups: Vec<Group>,
    /// The primitive in each lane of each group, `slots[4 g + lane]` (`u32::MAX` if unused).
    slots: Vec<u32>,
    /// The tests of the primitives that are not flat (spheres), with their slots; each group
    /// points at its own run.
    curved: Vec<(u32, Intersector)>,
    /// The groups of the only leaf, when the tree is one leaf.
    single_leaf: Option<(u32, u32)>,
}

/// Up to four primitives of a leaf: the flat ones tested together, the others one by one.
#[derive(Debug, Clone, Copy)]
struct Group {
    flat: Flat4,
    curved_first: u32,
    curved_count: u32,
}

/// Up to four children: their boxes, and per lane either a wide node (`counts[lane] == 0`,
/// `children[lane]` its index) or a leaf (`groups[children[lane]..][..counts[lane]]`).
#[derive(Debug, Clone, Copy)]
struct WideNode {
    boxes: Box4,
    children: [u32; 4],
    counts: [u32; 4],
}

/// The binary SAH tree the wide one is collapsed from.
struct BinaryTree {
    nodes: Vec<Node>,
    /// Primitive indices in leaf order.
    order: Vec<u32>,
}

impl Bvh {
    /// Build over `primitives[i]` for every `i` in `members`.
    pub fn build(primitives: &[Primitive], members: Vec<u32>) -> Self {
        if members.is_empty() {
            return Bvh::default();
        }
        let mut binary = BinaryTree {
            nodes: Vec::new(),
            order: members,
        };
        let bounds: Vec<Aabb> = primitives.iter().map(|p| p.shape.bounds()).collect();
        let len = binary.order.len();
        binary.build_node(&bounds, 0, len, 0);
        let mut wide = Vec::new();
        if binary.nodes[0].count > 0 {
            // A single leaf: a root with one lane.
            collapse_lanes(&binary.nodes, &[0], &mut wide);
        } else {
            collapse(&binary.nodes, 0, &mut wide);
        }
        let mut bvh = Bvh {
            wide,
            groups: Vec::new(),
            slots: Vec::new(),
            curved: Vec::new(),
            single_leaf: None,
        };
        // The collapse left leaves as runs of `binary.order`; make them runs of groups.
        for node in 0..bvh.wide.len() {
            for lane in 0..4 {
                let count = bvh.wide[node].counts[lane] as usize;
                if count == 0 {
                    continue;
                }
                let first = bvh.wide[node].children[lane] as usize;
                let members = &binary.order[first..first + count];
                let first_group = bvh.groups.len() as u32;
                for chunk in members.chunks(4) {
                    bvh.push_group(primitives, chunk);
                }
                bvh.wide[node].children[lane] = first_group;
                bvh.wide[node].counts[lane] = bvh.groups.len() as u32 - first_group;
            }
        }
        if binary.nodes[0].count > 0 {
            bvh.single_leaf = Some((bvh.wide[0].children[0], bvh.wide[0].counts[0]));
        }
        bvh
    }

    fn push_group(&mut self, primitives: &[Primitive], members: &[u32]) {
        let tests: ArrayVec<Intersector, 4> = members
            .iter()
            .map(|&p| Intersector::new(&primitives[p as usize].shape))
            .collect();
        let curved_first = self.curved.len() as u32;
        let base = self.slots.len() as u32;
        for (lane, test) in tests.iter().enumerate() {
            if let Intersector::Other(_) = test {
                self.curved.push((base + lane as u32, *test));
            }
        }
        self.slots.extend(members);
        self.slots.resize(base as usize + 4, u32::MAX);
        self.groups.push(Group {
            flat: Flat4::new(&tests),
            curved_first,
            curved_count: self.curved.len() as u32 - curved_first,
        });
    }
}

/// Append the wide node standing for binary inner node `index` (and, after it, those of its
/// wide descendants); return its position.
fn collapse(nodes: &[Node], index: usize, wide: &mut Vec<WideNode>) -> u32 {
    // Open the inner child of largest surface area until there are four children or only
    // leaves: the lanes then hold what a ray would most likely have to test anyway.
    let mut lanes: ArrayVec<usize, 4> = ArrayVec::new();
    lanes.push(index + 1);
    lanes.push(nodes[index].offset as usize);
    while lanes.len() < 4 {
        let widest = lanes
            .iter()
            .enumerate()
            .filter(|&(_, &n)| nodes[n].count == 0)
            .max_by(|a, b| {
                let area = |n: usize| nodes[n].bounds.surface_area();
                area(*a.1).total_cmp(&area(*b.1))
            })
            .map(|(k, _)| k);
        let Some(k) = widest else { break };
        let opened = lanes[k];
        lanes[k] = opened + 1;
        lanes.push(nodes[opened].offset as usize);
    }
    collapse_lanes(nodes, &lanes, wide)
}

fn collapse_lanes(nodes: &[Node], lanes: &[usize], wide: &mut Vec<WideNode>) -> u32 {
    let position = wide.len();
    let boxes: ArrayVec<Aabb, 4> = lanes.iter().map(|&n| nodes[n].bounds).collect();
    wide.push(WideNode {
        boxes: Box4::new(&boxes),
        children: [0; 4],
        counts: [0; 4],
    });
    for (lane, &n) in lanes.iter().enumerate() {
        let (child, count) = if nodes[n].count > 0 {
            (nodes[n].offset, nodes[n].count)
        } else {
            (collapse(nodes, n, wide), 0)
        };
        wide[position].children[lane] = child;
        wide[position].counts[lane] = count;
    }
    position as u32
}

impl BinaryTree {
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
}

impl Bvh {
    /// Nearest hit with `t` in `(t_min, t_max)`.
    pub fn closest(
        &self,
        primitives: &[Primitive],
        ray: &Ray,
        t_min: f64,
        t_max: f64,
    ) -> Option<Hit> {
        let mut best: Option<(f64, usize)> = None;
        let mut limit = t_max;
        match self.single_leaf {
            // One leaf for the whole scene (a few primitives) is tested without its box, which
            // would only spare the tests of rays that miss everything at the price of preparing
            // every ray for the box test (callgrind on the two-quad corner: a third more
            // instructions per ray).
            Some((first, count)) => self.nearest_in(
                first as usize,
                count as usize,
                ray,
                t_min,
                &mut limit,
                &mut best,
            ),
            None => self.traverse(ray, t_max, true, |first, count| {
                self.nearest_in(first, count, ray, t_min, &mut limit, &mut best);
                (limit, false)
            }),
        }
        best.map(|(t, slot)| {
            let p = self.slots[slot];
            Hit {
                t,
                normal: primitives[p as usize].shape.normal_at(ray.at(t)),
                primitive: p,
            }
        })
    }

    /// True if anything lies strictly between `t_min` and `t_max` along the ray.
    pub fn occluded(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        if let Some((first, count)) = self.single_leaf {
            return self.any_in(first as usize, count as usize, ray, t_min, t_max);
        }
        let mut hit = false;
        // Any occluder will do: children are visited in the order they were stored, unsorted.
        self.traverse(ray, t_max, false, |first, count| {
            hit = self.any_in(first, count, ray, t_min, t_max);
            (t_max, hit)
        });
        hit
    }

    /// The nearest hit in `groups[first..first + count]` nearer than `limit`: it becomes `best`
    /// (distance and slot) and the new `limit`.
    #[inline(always)]
    fn nearest_in(
        &self,
        first: usize,
        count: usize,
        ray: &Ray,
        t_min: f64,
        limit: &mut f64,
        best: &mut Option<(f64, usize)>,
    ) {
        for (g, group) in self.groups[first..first + count].iter().enumerate() {
            let slot = 4 * (first + g);
            let (mut planes, t) = group.flat.plane_distances(ray, t_min, *limit);
            // Lane by lane with the limit shrinking, as one primitive after the other: of equal
            // distances the first lane's wins.
            while planes != 0 {
                let lane = planes.trailing_zeros() as usize;
                planes &= planes - 1;
                if t[lane] < *limit && group.flat.inside(lane, ray, t[lane]) {
                    *limit = t[lane];
                    *best = Some((*limit, slot + lane));
                }
            }
            for &(slot, test) in group.curved(&self.curved) {
                // (An empty run for most groups: a scene without spheres pays a comparison.)
                if let Some(t) = test.distance(ray, t_min, *limit) {
                    *limit = t;
                    *best = Some((t, slot as usize));
                }
            }
        }
    }

    /// Whether anything in `groups[first..first + count]` is hit in `(t_min, t_max)`.
    #[inline(always)]
    fn any_in(&self, first: usize, count: usize, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        // A plain loop: as `Iterator::any` over the groups it was not inlined (callgrind).
        for group in &self.groups[first..first + count] {
            if group.flat.any_hit(ray, t_min, t_max) {
                return true;
            }
            for (_, test) in group.curved(&self.curved) {
                if test.distance(ray, t_min, t_max).is_some() {
                    return true;
                }
            }
        }
        false
    }

    /// Visit the leaves the ray enters, nearest entry first when `sorted`. `visit(first, count)`
    /// tests `tests[first..first + count]` and returns the new distance limit and whether to stop.
    fn traverse(
        &self,
        ray: &Ray,
        t_max: f64,
        sorted: bool,
        mut visit: impl FnMut(usize, usize) -> (f64, bool),
    ) {
        if self.wide.is_empty() {
            return;
        }
        let prepared = RayF32::new(ray);
        // Rounded to nearest: one relative rounding, which `EXIT_SLACK` allows for.
        let mut limit = t_max as f32;
        // A child is pushed with the distance at which the ray enters its box, so that when it
        // is popped the test against the shrunken limit is one comparison, not a second box
        // test. The stack is not zeroed for every ray (an ArrayVec): on a two-primitive scene
        // that was a tenth of a ray's cost.
        let mut stack: ArrayVec<Pending, { 3 * STACK_SIZE + 4 }> = ArrayVec::new();
        stack.push(Pending {
            child: 0,
            count: 0,
            entry: 0.0,
        });
        while let Some(pending) = stack.pop() {
            if !(pending.entry <= limit * EXIT_SLACK) {
                continue;
            }
            if pending.count > 0 {
                let (new_limit, stop) = visit(pending.child as usize, pending.count as usize);
                if stop {
                    return;
                }
                limit = new_limit as f32;
                continue;
            }
            let node = &self.wide[pending.child as usize];
            let (mut mask, entries) = node.boxes.entries(&prepared, limit);
            let entries = entries.to_array();
            // Push the entered children farthest first, so that the nearest is popped first.
            // Insertion into a list kept farthest first (when sorted): at most four entries.
            let mut far_first = [(0.0f32, 0u32); 4];
            let mut entered = 0;
            while mask != 0 {
                let lane = mask.trailing_zeros();
                mask &= mask - 1;
                let entry = entries[lane as usize & 3];
                let mut j = entered;
                while sorted && j > 0 && far_first[j - 1].0 < entry {
                    far_first[j] = far_first[j - 1];
                    j -= 1;
                }
                far_first[j] = (entry, lane);
                entered += 1;
            }
            for &(entry, lane) in &far_first[..entered] {
                stack.push(Pending {
                    child: node.children[lane as usize],
                    count: node.counts[lane as usize],
                    entry,
                });
            }
        }
    }

    pub fn node_count(&self) -> usize {
        self.wide.len()
    }
}

impl Group {
    #[inline]
    fn curved<'a>(&self, bvh_curved: &'a [(u32, Intersector)]) -> &'a [(u32, Intersector)] {
        if self.curved_count == 0 {
            return &[];
        }
        &bvh_curved[self.curved_first as usize..][..self.curved_count as usize]
    }
}

/// A child waiting on the traversal stack.
#[derive(Debug, Clone, Copy)]
struct Pending {
    /// Wide node index, or a leaf's first group when `count > 0`.
    child: u32,
    count: u32,
    /// Where the ray enters the child's box (a lower bound to within `EXIT_SLACK`).
    entry: f32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;

    /// Brute force and the BVH must agree on the nearest hit for random rays through random
    /// triangles: the BVH is an acceleration, never a change of answer.
    #[test]
    fn bvh_agrees_with_brute_force() {
        let mut next = crate::geometry::test_stream::uniforms(12345);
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

    /// The nearest hit by the same prepared tests over every primitive.
    fn brute_force(tests: &[Intersector], ray: &Ray, t_max: f64) -> Option<f64> {
        tests
            .iter()
            .filter_map(|test| test.distance(ray, 0.0, t_max))
            .min_by(|a, b| a.total_cmp(b))
    }

    /// Triangle soups with shared vertices and edges (grid meshes, folded, at several scales and
    /// kilometre offsets) and rays aimed exactly at vertices, edge points and faces, axis-parallel
    /// rays and rays in a mesh's own plane: the wide BVH's f32 boxes must never lose a hit. The
    /// brute force runs the very same prepared tests on every primitive, so the nearest distance
    /// must agree to the bit, and the BVH's primitive must be one that the brute force finds at
    /// that distance (shared edges tie).
    #[test]
    fn wide_bvh_finds_what_a_loop_over_all_primitives_finds() {
        let mut next = crate::geometry::test_stream::uniforms(2024);
        let (mut hits, mut grazing, mut rays_total) = (0, 0, 0);
        for scene in 0..24 {
            let scale = [1e-3, 1.0, 1e3][scene % 3];
            let offset = if scene % 4 == 3 {
                Vec3::new(2e3, -1e3, 5e2)
            } else {
                Vec3::ZERO
            };
            let mut prims = Vec::new();
            let mut vertices = Vec::new();
            // A folded grid: vertices shared by up to six triangles.
            let n = 2 + scene % 9;
            let fold = next();
            let grid = |i: usize, j: usize| {
                let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
                offset + Vec3::new(x, y, fold * (x - 0.5).abs()) * scale
            };
            for i in 0..n {
                for j in 0..n {
                    let (a, b, c, d) = (
                        grid(i, j),
                        grid(i + 1, j),
                        grid(i, j + 1),
                        grid(i + 1, j + 1),
                    );
                    for (p0, p1, p2) in [(a, b, d), (a, d, c)] {
                        prims.push(Shape::Triangle {
                            p0,
                            e1: p1 - p0,
                            e2: p2 - p0,
                        });
                    }
                    vertices.push(a);
                }
            }
            // A soup of random triangles and parallelograms around it, some sharing grid vertices.
            for k in 0..(20 + 15 * (scene % 5)) {
                let p0 = if k % 3 == 0 {
                    vertices[k % vertices.len()]
                } else {
                    offset + Vec3::new(next(), next(), next() - 0.5) * scale
                };
                let e1 = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 0.4 * scale;
                let e2 = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 0.4 * scale;
                prims.push(if k % 2 == 0 {
                    Shape::Triangle { p0, e1, e2 }
                } else {
                    Shape::Parallelogram {
                        corner: p0,
                        u: e1,
                        v: e2,
                    }
                });
            }
            // Spheres share the leaves' groups with flat primitives but are tested aside.
            for _ in 0..(scene % 3) {
                prims.push(Shape::Sphere {
                    center: offset + Vec3::new(next(), next(), next() * 0.5) * scale,
                    radius: 0.1 * scale,
                });
            }
            let prims: Vec<Primitive> = prims
                .into_iter()
                .map(|shape| Primitive {
                    shape,
                    material: 0,
                    emitter: None,
                })
                .collect();
            let bvh = Bvh::build(&prims, (0..prims.len() as u32).collect());
            let tests: Vec<Intersector> =
                prims.iter().map(|p| Intersector::new(&p.shape)).collect();
            for r in 0..400 {
                let o =
                    offset + (Vec3::new(next(), next(), next()) * 2.0 - Vec3::splat(0.5)) * scale;
                let target = match r % 4 {
                    // A shared vertex, exactly.
                    0 => vertices[(next() * vertices.len() as f64) as usize],
                    // A point of a shared edge.
                    1 => {
                        let v = vertices[(next() * vertices.len() as f64) as usize];
                        v + (grid(1, 1) - grid(0, 0)) * (next() * 0.0 + 0.5)
                    }
                    _ => offset + Vec3::new(next(), next(), next() * 0.5) * scale,
                };
                let mut ray = Ray::new(o, (target - o).normalize());
                if r % 9 == 0 {
                    // Axis-parallel: reciprocals of zero.
                    ray.direction = Vec3::new(0.0, 0.0, if next() < 0.5 { 1.0 } else { -1.0 });
                }
                if r % 11 == 0 {
                    // In the grid's plane z = offset.z (its unfolded edge row), along a mesh line.
                    ray = Ray::new(Vec3::new(o.x, offset.y, offset.z), Vec3::X);
                    grazing += 1;
                }
                rays_total += 1;
                for t_max in [f64::INFINITY, 0.7 * scale] {
                    let brute = brute_force(&tests, &ray, t_max);
                    let fast = bvh.closest(&prims, &ray, 0.0, t_max);
                    match (brute, &fast) {
                        (Some(t), Some(hit)) => {
                            assert_eq!(t.to_bits(), hit.t.to_bits(), "scene {scene}, ray {r}");
                            let test = tests[hit.primitive as usize];
                            assert_eq!(test.distance(&ray, 0.0, t_max), Some(t));
                            hits += 1;
                        }
                        (None, None) => {}
                        _ => panic!("scene {scene}, ray {r}: brute {brute:?}, bvh {fast:?}"),
                    }
                    assert_eq!(
                        bvh.occluded(&ray, 0.0, t_max),
                        brute.is_some(),
                        "scene {scene}, ray {r}, t_max {t_max}"
                    );
                    // A shadow ray stopping just short of the nearest hit sees nothing nearer.
                    if let Some(t) = brute {
                        assert_eq!(
                            bvh.occluded(&ray, 0.0, t),
                            brute_force(&tests, &ray, t).is_some()
                        );
                    }
                }
            }
        }
        assert!(
            hits > 3000 && grazing > 500,
            "{hits} hits, {grazing} grazing of {rays_total}"
        );
    }

    /// A tree over one primitive (a root with one leaf lane) and over none.
    #[test]
    fn tiny_trees() {
        let quad = Primitive {
            shape: Shape::Parallelogram {
                corner: Vec3::new(1.0, -1.0, -1.0),
                u: Vec3::new(0.0, 2.0, 0.0),
                v: Vec3::new(0.0, 0.0, 2.0),
            },
            material: 0,
            emitter: None,
        };
        let bvh = Bvh::build(&[quad], vec![0]);
        assert_eq!(bvh.node_count(), 1);
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        assert_eq!(
            bvh.closest(&[quad], &ray, 0.0, f64::INFINITY).unwrap().t,
            1.0
        );
        assert!(bvh.occluded(&ray, 0.0, 2.0) && !bvh.occluded(&ray, 0.0, 0.5));
        let empty = Bvh::build(&[quad], vec![]);
        assert!(empty.closest(&[quad], &ray, 0.0, f64::INFINITY).is_none());
        assert!(!empty.occluded(&ray, 0.0, f64::INFINITY));
    }
}
