//! Adaptive subdivision of a patch into leaves where one patch-sized element is too coarse: near
//! the point that gathers from it, or near the light that lights it.
//!
//! A patch far from both is integrated well by its centre (the errors are second order in its
//! size over the distance); a patch beside the gathering point (the corner of two walls) or under
//! the light is not: there the form factor, the irradiance and the path length all vary across
//! it, and their product's weighting of early against late arrivals is a first-order error in
//! the time profile. Splitting such a patch into a quadtree of leaves, each small against its
//! own distance, brings it back to second order at a cost that grows only with the log of the
//! patch size over the distance.

use super::patches::Side;
use crate::geometry::Vec3;

/// The side cut in four equal quarters (a parallelogram's four, a triangle's three corners and
/// its inverted middle), each facing the same way: the side's first split as leaves, as sides.
pub fn quarters_of(side: &Side) -> [Side; 4] {
    Leaf::of_side(side).split().map(|leaf| {
        let (polygon, vertex_count) = leaf.polygon();
        Side {
            center: leaf.center(),
            area: 0.25 * side.area,
            polygon,
            vertex_count,
            edge_a: leaf.edge_a,
            edge_b: leaf.edge_b,
            ..side.clone()
        }
    })
}

/// A piece of a patch: a parallelogram (`base`, `base + edge_a`, `base + edge_a + edge_b`,
/// `base + edge_b`) or a triangle (`base`, `base + edge_a`, `base + edge_b`).
#[derive(Debug, Clone, Copy)]
pub struct Leaf {
    pub base: Vec3,
    pub edge_a: Vec3,
    pub edge_b: Vec3,
    pub triangle: bool,
}

impl Leaf {
    /// The leaf that is the whole side.
    pub fn of_side(side: &Side) -> Leaf {
        let p = side.polygon();
        Leaf {
            base: p[0],
            edge_a: p[1] - p[0],
            edge_b: if side.vertex_count == 3 {
                p[2] - p[0]
            } else {
                p[3] - p[0]
            },
            triangle: side.vertex_count == 3,
        }
    }

    pub fn center(&self) -> Vec3 {
        if self.triangle {
            self.base + (self.edge_a + self.edge_b) / 3.0
        } else {
            self.base + 0.5 * (self.edge_a + self.edge_b)
        }
    }

    pub fn area(&self) -> f64 {
        let parallelogram = self.edge_a.cross(self.edge_b).length();
        if self.triangle {
            0.5 * parallelogram
        } else {
            parallelogram
        }
    }

    /// The longest of its edges (a triangle's third edge included).
    pub fn size(&self) -> f64 {
        let longest = self.edge_a.length().max(self.edge_b.length());
        if self.triangle {
            longest.max((self.edge_a - self.edge_b).length())
        } else {
            longest.max((self.edge_a + self.edge_b).length())
        }
    }

    /// Quadrature points in its own (edge_a, edge_b) coordinates, each standing for a quarter of
    /// it (the leaf split once): a parallelogram's four quarter centres, a triangle's three corner
    /// triangles' and its middle one's centroids. Being the centres of a tiling, they can carry
    /// the leaf's energy and its time profile each over its own quarter without gaps.
    pub fn quarter_coordinates(&self) -> &'static [(f64, f64); 4] {
        const PARALLELOGRAM: [(f64, f64); 4] =
            [(0.25, 0.25), (0.25, 0.75), (0.75, 0.25), (0.75, 0.75)];
        const SIXTH: f64 = 1.0 / 6.0;
        const THIRD: f64 = 1.0 / 3.0;
        const TRIANGLE: [(f64, f64); 4] = [
            (SIXTH, SIXTH),
            (4.0 * SIXTH, SIXTH),
            (SIXTH, 4.0 * SIXTH),
            (THIRD, THIRD),
        ];
        if self.triangle {
            &TRIANGLE
        } else {
            &PARALLELOGRAM
        }
    }

    /// The points of `quarter_coordinates` in space.
    pub fn quarter_centres(&self) -> [Vec3; 4] {
        self.quarter_coordinates()
            .map(|(u, v)| self.base + self.edge_a * u + self.edge_b * v)
    }

    /// Its vertices, in order around it, and how many there are.
    pub fn polygon(&self) -> ([Vec3; 4], usize) {
        let b = self.base;
        if self.triangle {
            ([b, b + self.edge_a, b + self.edge_b, Vec3::ZERO], 3)
        } else {
            (
                [
                    b,
                    b + self.edge_a,
                    b + self.edge_a + self.edge_b,
                    b + self.edge_b,
                ],
                4,
            )
        }
    }

    /// The four leaves of one split: quarters of a parallelogram; for a triangle, the three
    /// corner triangles and the inverted middle one.
    pub fn split(&self) -> [Leaf; 4] {
        let (a, b) = (0.5 * self.edge_a, 0.5 * self.edge_b);
        let leaf = |base: Vec3, edge_a: Vec3, edge_b: Vec3| Leaf {
            base,
            edge_a,
            edge_b,
            triangle: self.triangle,
        };
        if self.triangle {
            [
                leaf(self.base, a, b),
                leaf(self.base + a, a, b),
                leaf(self.base + b, a, b),
                leaf(self.base + a + b, -a, -b),
            ]
        } else {
            [
                leaf(self.base, a, b),
                leaf(self.base + a, a, b),
                leaf(self.base + b, a, b),
                leaf(self.base + a + b, a, b),
            ]
        }
    }
}

impl Leaf {
    /// The leaves of one refinement step: a parallelogram more than twice as long as it is wide
    /// is halved across its long edge (quartering a sliver would make slivers of slivers: a
    /// strip beside a corner would become thousands of leaves), anything else is split in four.
    /// Returns the children and how many there are.
    pub fn children(&self) -> ([Leaf; 4], usize) {
        let (la, lb) = (self.edge_a.length(), self.edge_b.length());
        if !self.triangle && (la > 2.0 * lb || lb > 2.0 * la) {
            let half = |edge_a: Vec3, edge_b: Vec3, base: Vec3| Leaf {
                base,
                edge_a,
                edge_b,
                triangle: false,
            };
            let pair = if la > lb {
                let a = 0.5 * self.edge_a;
                [
                    half(a, self.edge_b, self.base),
                    half(a, self.edge_b, self.base + a),
                ]
            } else {
                let b = 0.5 * self.edge_b;
                [
                    half(self.edge_a, b, self.base),
                    half(self.edge_a, b, self.base + b),
                ]
            };
            return ([pair[0], pair[1], pair[0], pair[1]], 2);
        }
        (self.split(), 4)
    }
}

/// Visit the leaves of `root`: a leaf is refined (see `children`; halvings of slivers do not
/// count as splits) while `too_coarse(leaf)` says so and it
/// is fewer than `max_depth` splits from the root. The leaves tile the root exactly.
pub fn for_each_leaf(
    root: Leaf,
    max_depth: u32,
    too_coarse: &impl Fn(&Leaf) -> bool,
    visit: &mut impl FnMut(&Leaf),
) {
    if max_depth > 0 && too_coarse(&root) {
        let (children, count) = root.children();
        let depth = if count == 4 { max_depth - 1 } else { max_depth };
        for child in &children[..count] {
            for_each_leaf(*child, depth, too_coarse, visit);
        }
    } else {
        visit(&root);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiles(root: Leaf) {
        let target = Vec3::new(0.05, 0.02, 0.0);
        let mut area = 0.0;
        let mut moment = Vec3::ZERO;
        let mut count = 0;
        for_each_leaf(
            root,
            6,
            &|l: &Leaf| l.size() > 0.5 * (l.center() - target).length(),
            &mut |l| {
                area += l.area();
                moment += l.center() * l.area();
                count += 1;
            },
        );
        // The leaves cover the root once: same area and same centroid, to rounding.
        assert!((area - root.area()).abs() <= 1e-12 * root.area(), "{area}");
        assert!((moment / area - root.center()).length() < 1e-12);
        // Refined toward the target only: far fewer leaves than a uniform 4^6 split.
        assert!(count > 4 && count < 200, "{count}");
    }

    #[test]
    fn slivers_are_halved_across_their_length_not_quartered() {
        let sliver = Leaf {
            base: Vec3::ZERO,
            edge_a: Vec3::new(2.0, 0.0, 0.0),
            edge_b: Vec3::new(0.0, 0.05, 0.0),
            triangle: false,
        };
        let (children, count) = sliver.children();
        assert_eq!(count, 2);
        assert!((children[0].area() + children[1].area() - sliver.area()).abs() < 1e-15);
        assert!((children[1].base - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-15);
        // Refining a sliver toward a point on it stays cheap: halvings are not counted as
        // splits, and each leaf ends small against its distance only near the point.
        let target = Vec3::new(0.3, 0.0, 0.0);
        let mut count = 0;
        let mut area = 0.0;
        for_each_leaf(
            sliver,
            6,
            &|l: &Leaf| l.size() > 0.5 * (l.center() - target).length(),
            &mut |l| {
                count += 1;
                area += l.area();
            },
        );
        assert!((area - sliver.area()).abs() < 1e-12 * sliver.area());
        // Quartering every time, as for squares, cuts the sliver into far more leaves.
        fn quartered(l: Leaf, depth: u32, target: Vec3) -> usize {
            if depth > 0 && l.size() > 0.5 * (l.center() - target).length() {
                l.split()
                    .into_iter()
                    .map(|c| quartered(c, depth - 1, target))
                    .sum()
            } else {
                1
            }
        }
        let by_quarters = quartered(sliver, 6, target);
        assert!(
            2 * count < by_quarters,
            "{count} leaves, {by_quarters} by quarters"
        );
    }

    #[test]
    fn quadtrees_of_parallelograms_and_triangles_tile_their_root() {
        let base = Vec3::new(0.0, 0.0, 0.0);
        let (a, b) = (Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.3, 0.8, 0.0));
        tiles(Leaf {
            base,
            edge_a: a,
            edge_b: b,
            triangle: false,
        });
        tiles(Leaf {
            base,
            edge_a: a,
            edge_b: b,
            triangle: true,
        });
    }
}
