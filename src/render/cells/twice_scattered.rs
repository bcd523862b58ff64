//! Whether light scattered twice or more can arrive inside the window at all: a certified lower
//! bound on the shortest path light -> x1 -> x2 -> eye over pairs of scattering patches, by
//! branch and bound. When it exceeds the window's budget, the solver computes bounce 1 and stops.
//!
//! Why two scatterings bound all later ones: a path light -> x1 -> x2 -> ... -> xk -> eye is at
//! least |light - x1| + |x1 - x2| + |x2 - eye| long (the triangle inequality folds the legs after
//! x2 into one), and x1, x2 lie on scattering patches that face each other.

use super::patches::{Reach, Side};
use crate::geometry::Vec3;
use std::collections::BinaryHeap;

/// Pair evaluations at most; past this the answer is "may arrive" (safe: bounce 2 is computed).
const WORK_MAX: usize = 4_000_000;

/// Pairs waiting in one root pair's queue at most (about 240 bytes each, so 60 MB): past this the
/// answer is "may arrive". A queue that grows by three per step would otherwise hold up to three
/// times `WORK_MAX` pairs (the stability suite's coincident planes once held 1.9 GB here).
const QUEUE_MAX: usize = 1 << 18;

/// Piece radius, relative to the budget, below which a pair is not split further.
const RESOLUTION: f64 = 1e-9;

/// A pair of pieces waiting to be examined, ordered so the lowest bound comes out first.
struct Candidate {
    low: f64,
    a: Piece,
    b: Piece,
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Self) -> bool {
        self.low.total_cmp(&other.low).is_eq()
    }
}

impl Eq for Candidate {}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Candidate {
    /// Reversed: `BinaryHeap` is a max-heap and the search wants the smallest bound.
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.low.total_cmp(&self.low)
    }
}

/// A convex piece of one patch side: a parallelogram or a triangle, on the side's plane.
#[derive(Clone, Copy)]
struct Piece {
    vertices: [Vec3; 4],
    count: usize,
    side: usize,
}

impl Piece {
    fn of(side: &Side, j: usize) -> Piece {
        Piece {
            vertices: side.polygon,
            count: side.vertex_count,
            side: j,
        }
    }

    fn vertices(&self) -> &[Vec3] {
        &self.vertices[..self.count]
    }

    fn centre(&self) -> Vec3 {
        let sum = self
            .vertices()
            .iter()
            .fold(Vec3::new(0.0, 0.0, 0.0), |a, &v| a + v);
        sum / self.count as f64
    }

    /// The centre and the distance to the farthest vertex (every point is within it: convex).
    fn ball(&self) -> (Vec3, f64) {
        let c = self.centre();
        let r = self
            .vertices()
            .iter()
            .map(|&v| (v - c).length())
            .fold(0.0, f64::max);
        (c, r)
    }

    /// Four pieces covering this one: a parallelogram by its edge midpoints, a triangle by
    /// the midpoints of its sides.
    fn split(&self) -> [Piece; 4] {
        let v = self.vertices;
        let mid = |a: Vec3, b: Vec3| 0.5 * (a + b);
        let make = |vs: [Vec3; 4]| Piece {
            vertices: vs,
            count: self.count,
            side: self.side,
        };
        if self.count == 3 {
            let (a, b, c) = (v[0], v[1], v[2]);
            let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
            [
                make([a, ab, ca, ca]),
                make([ab, b, bc, bc]),
                make([ca, bc, c, c]),
                make([ab, bc, ca, ca]),
            ]
        } else {
            // Vertices in order around the parallelogram: v0, v1, v2, v3.
            let centre = self.centre();
            let (m01, m12, m23, m30) = (
                mid(v[0], v[1]),
                mid(v[1], v[2]),
                mid(v[2], v[3]),
                mid(v[3], v[0]),
            );
            [
                make([v[0], m01, centre, m30]),
                make([m01, v[1], m12, centre]),
                make([centre, m12, v[2], m23]),
                make([m30, centre, m23, v[3]]),
            ]
        }
    }

    /// Whether some point of the piece lies strictly in front of the plane through `origin`
    /// with normal `normal` (further than `margin`).
    fn reaches_in_front_of(&self, origin: Vec3, normal: Vec3, margin: f64) -> bool {
        self.vertices()
            .iter()
            .any(|&v| (v - origin).dot(normal) > margin)
    }
}

/// What the search found about light scattered twice or more.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum TwiceScattered {
    /// Such light may arrive inside the window (a pair of patches admits a short enough path,
    /// or the search ran out of work before it could rule one out).
    MayArrive,
    /// Every such path is at least `shortest_m` long, more than the window's budget.
    Never { shortest_m: f64 },
}

/// Search the pairs of scattering `sides` (albedo > 0) for a path light -> x1 -> x2 -> eye no
/// longer than `reach.budget_m`.
pub(super) fn twice_scattered(sides: &[Side], reach: &Reach) -> TwiceScattered {
    search(sides, reach).0
}

/// The search, with the number of pairs it examined.
fn search(sides: &[Side], reach: &Reach) -> (TwiceScattered, usize) {
    let budget = reach.budget_m;
    let to_light = |c: Vec3, r: f64| {
        reach
            .sources
            .iter()
            .map(|&(s, sr)| ((c - s).length() - r - sr).max(0.0))
            .fold(f64::INFINITY, f64::min)
    };
    let to_eye = |c: Vec3, r: f64| ((c - reach.eye).length() - r).max(0.0);
    // A first scatterer must face some source, a second must face the eye.
    let faces_a_source = |s: &Side| {
        reach
            .sources
            .iter()
            .any(|&(p, r)| (p - s.center).dot(s.normal) > -r)
    };
    let scatterers: Vec<usize> = (0..sides.len())
        .filter(|&j| sides[j].albedo > 0.0)
        .collect();
    let firsts: Vec<usize> = scatterers
        .iter()
        .copied()
        .filter(|&j| faces_a_source(&sides[j]))
        .collect();
    let seconds: Vec<usize> = scatterers
        .iter()
        .copied()
        .filter(|&j| (reach.eye - sides[j].center).dot(sides[j].normal) > 0.0)
        .collect();
    let mut work = 0usize;
    let mut shortest = f64::INFINITY;
    // Lower bound of light -> a -> b -> eye over the two pieces, or None when they cannot
    // carry light from one to the other (b behind a's side or a behind b's).
    let bound = |a: &Piece, b: &Piece| -> Option<f64> {
        let (sa, sb) = (&sides[a.side], &sides[b.side]);
        let margin = 1e-9 * (1.0 + sa.center.length() + sb.center.length());
        if !b.reaches_in_front_of(sa.center, sa.normal, margin)
            || !a.reaches_in_front_of(sb.center, sb.normal, margin)
        {
            return None;
        }
        let ((ca, ra), (cb, rb)) = (a.ball(), b.ball());
        Some(to_light(ca, ra) + ((ca - cb).length() - ra - rb).max(0.0) + to_eye(cb, rb))
    };
    // Pieces smaller than this cannot tell a path of exactly the budget from one just past it:
    // such a pair is answered "may arrive" (safe) rather than split towards rounding noise.
    let resolution = RESOLUTION * budget;
    let mut queue: BinaryHeap<Candidate> = BinaryHeap::new();
    for &i in &firsts {
        let a = Piece::of(&sides[i], i);
        let (ca, ra) = a.ball();
        if to_light(ca, ra) > budget {
            shortest = shortest.min(to_light(ca, ra));
            continue;
        }
        for &j in &seconds {
            if j == i {
                continue;
            }
            let b = Piece::of(&sides[j], j);
            // Lowest bound first: where a short path exists it is found near the pair's
            // shortest path, not along the rim of the budget's ellipsoid, where a depth-first
            // walk would split pieces down to rounding without deciding.
            queue.clear();
            if let Some(low) = bound(&a, &b) {
                queue.push(Candidate { low, a, b });
            }
            while let Some(Candidate { low, a, b }) = queue.pop() {
                work += 1;
                if work > WORK_MAX || queue.len() > QUEUE_MAX {
                    return (TwiceScattered::MayArrive, work);
                }
                if low > budget {
                    // Every pair left is at least this long.
                    shortest = shortest.min(low);
                    break;
                }
                // A real (if perhaps occluded) path through the two centres within the budget:
                // light scattered twice may arrive.
                let (ca, cb) = (a.centre(), b.centre());
                if to_light(ca, 0.0) + (ca - cb).length() + to_eye(cb, 0.0) <= budget {
                    return (TwiceScattered::MayArrive, work);
                }
                // Split the larger piece: the bound's slack is four radii.
                let (ra, rb) = (a.ball().1, b.ball().1);
                if ra.max(rb) < resolution {
                    return (TwiceScattered::MayArrive, work);
                }
                let children: [(Piece, Piece); 4] = if ra >= rb {
                    a.split().map(|p| (p, b))
                } else {
                    b.split().map(|p| (a, p))
                };
                for (a, b) in children {
                    if let Some(low) = bound(&a, &b) {
                        queue.push(Candidate { low, a, b });
                    }
                }
            }
        }
    }
    (
        TwiceScattered::Never {
            shortest_m: shortest,
        },
        work,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square at height `z` facing `up` or down.
    fn square(z: f64, up: bool) -> Side {
        let v = |x: f64, y: f64| Vec3::new(x, y, z);
        let polygon = [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)];
        Side {
            center: v(0.5, 0.5),
            normal: Vec3::new(0.0, 0.0, if up { 1.0 } else { -1.0 }),
            area: 1.0,
            polygon,
            vertex_count: 4,
            edge_a: Vec3::new(1.0, 0.0, 0.0),
            edge_b: Vec3::new(0.0, 1.0, 0.0),
            albedo: 0.5,
            emitted_radiance: 0.0,
            primitive: 0,
        }
    }

    fn between(budget_m: f64) -> Reach {
        let mid = Vec3::new(0.5, 0.5, 0.5);
        Reach {
            sources: vec![(mid, 0.0)],
            eye: mid,
            budget_m,
        }
    }

    #[test]
    fn two_facing_squares_scatter_twice_from_two_metres() {
        // Floor and ceiling 1 m apart, light and eye half way: light -> floor -> ceiling -> eye
        // is shortest straight up and down, 0.5 + 1 + 0.5 = 2 m.
        let sides = [square(0.0, true), square(1.0, false)];
        match twice_scattered(&sides, &between(1.95)) {
            TwiceScattered::Never { shortest_m } => assert!(shortest_m > 1.95),
            other => panic!("1.95 m is too short for two scatterings: {other:?}"),
        }
        assert_eq!(
            twice_scattered(&sides, &between(2.05)),
            TwiceScattered::MayArrive
        );
        // Two squares that face away from each other carry nothing from one to the other.
        let away = [square(0.0, false), square(1.0, true)];
        assert!(matches!(
            twice_scattered(&away, &between(100.0)),
            TwiceScattered::Never { .. }
        ));
    }

    /// A square of side `size` centred on the origin at height `z`.
    fn centred_square(size: f64, z: f64, up: bool) -> Side {
        let mut side = square(z, up);
        let h = 0.5 * size;
        let v = |x: f64, y: f64| Vec3::new(x, y, z);
        side.polygon = [v(-h, -h), v(h, -h), v(h, h), v(-h, h)];
        side.center = v(0.0, 0.0);
        side.edge_a = Vec3::new(size, 0.0, 0.0);
        side.edge_b = Vec3::new(0.0, size, 0.0);
        side.area = size * size;
        side
    }

    #[test]
    fn planes_a_tenth_of_a_micron_apart_are_decided_near_the_light_not_at_the_rim() {
        // The stability suite's coincident planes: light and eye 4e-8 m above a floor, a ceiling
        // 1e-7 m above it, a 1 cm window. Paths of 2e-7 m exist under the light; a depth-first
        // walk split pieces along the rim where the path is exactly 1 cm until the work cap
        // (and held 1.9 GB of pieces). Lowest bound first finds the short path in a few steps.
        let light = Vec3::new(0.1, 0.2, 4e-8);
        let sides = [
            centred_square(2.0, 0.0, true),
            centred_square(2.0, 1e-7, false),
        ];
        let reach = Reach {
            sources: vec![(light, 0.0)],
            eye: light,
            budget_m: 0.01,
        };
        let (answer, work) = search(&sides, &reach);
        assert_eq!(answer, TwiceScattered::MayArrive);
        assert!(work < 1000, "{work} pairs examined");
        // Below 2e-7 m of budget nothing can arrive, and the search proves it.
        let tight = Reach {
            budget_m: 1.9e-7,
            ..reach
        };
        let (answer, work) = search(&sides, &tight);
        assert!(
            matches!(answer, TwiceScattered::Never { shortest_m } if shortest_m > 1.9e-7),
            "{answer:?} after {work} pairs"
        );
    }

    #[test]
    fn a_split_piece_keeps_its_area_in_four_smaller_children() {
        let area = |p: &Piece| {
            let v = p.vertices();
            let twice = (1..v.len() - 1)
                .map(|i| (v[i] - v[0]).cross(v[i + 1] - v[0]).length())
                .sum::<f64>();
            0.5 * twice
        };
        let quad = Piece::of(&square(0.0, true), 0);
        let triangle = Piece {
            vertices: [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::ZERO,
            ],
            count: 3,
            side: 0,
        };
        for piece in [quad, triangle] {
            let children = piece.split();
            let sum: f64 = children.iter().map(area).sum();
            assert!((sum - area(&piece)).abs() < 1e-12, "{sum} {}", area(&piece));
            let (c, r) = piece.ball();
            for child in &children {
                for &v in child.vertices() {
                    assert!((v - c).length() <= r + 1e-12);
                }
                assert!(child.ball().1 < r);
            }
        }
    }
}
