//! Direct irradiance from the point lights tabulated on a lattice over each patch side, so that
//! gathering can read it at any point of the patch without a shadow ray per lookup.
//!
//! Bilinear interpolation between lattice nodes is second order where the irradiance is smooth;
//! across a shadow edge it blurs the edge over one lattice spacing (a first-order error confined
//! to the patches the edge crosses).

use super::leaves::Leaf;
use super::point_light_at;
use crate::geometry::Vec3;
use crate::scene::{Light, Scene};

/// Irradiance from one point light at `(m + 1)^2` nodes `base + (i/m) a + (j/m) b` of a side.
pub struct IrradianceLattice {
    base: Vec3,
    /// Dual basis: `s = (y - base) . dual_a`, `t = (y - base) . dual_b`.
    dual_a: Vec3,
    dual_b: Vec3,
    m: usize,
    /// Row-major over `i` (along `a`), then `j`.
    nodes: Vec<f64>,
}

impl IrradianceLattice {
    /// Tabulate `light` over `root` (facing `normal`) at `m` intervals per edge. `None` when the
    /// light reaches no node.
    pub fn new(scene: &Scene, light: &Light, root: &Leaf, normal: Vec3, m: usize) -> Option<Self> {
        let (a, b) = (root.edge_a, root.edge_b);
        // Solve for (s, t) with the Gram matrix of (a, b).
        let (aa, ab, bb) = (a.dot(a), a.dot(b), b.dot(b));
        let det = aa * bb - ab * ab;
        if det <= 0.0 {
            return None;
        }
        let dual_a = (a * bb - b * ab) / det;
        let dual_b = (b * aa - a * ab) / det;
        let mut nodes = Vec::with_capacity((m + 1) * (m + 1));
        let mut any = false;
        for i in 0..=m {
            for j in 0..=m {
                let y = root.base + a * (i as f64 / m as f64) + b * (j as f64 / m as f64);
                let e = point_light_at(scene, light, y, normal).map_or(0.0, |(e, ..)| e);
                any |= e > 0.0;
                nodes.push(e);
            }
        }
        any.then_some(IrradianceLattice {
            base: root.base,
            dual_a,
            dual_b,
            m,
            nodes,
        })
    }

    /// Irradiance at `y` (a point of the side's plane), bilinear between the nodes; points
    /// outside the side read its nearest edge.
    pub fn at(&self, y: Vec3) -> f64 {
        let d = y - self.base;
        let m = self.m as f64;
        let s = (d.dot(self.dual_a) * m).clamp(0.0, m);
        let t = (d.dot(self.dual_b) * m).clamp(0.0, m);
        let (i, j) = ((s as usize).min(self.m - 1), (t as usize).min(self.m - 1));
        let (fs, ft) = (s - i as f64, t - j as f64);
        let row = self.m + 1;
        let v = |i: usize, j: usize| self.nodes[i * row + j];
        (1.0 - fs) * ((1.0 - ft) * v(i, j) + ft * v(i, j + 1))
            + fs * ((1.0 - ft) * v(i + 1, j) + ft * v(i + 1, j + 1))
    }
}
