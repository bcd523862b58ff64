//! How much of an eye sample's cell an area light covers, and how far the covered part is from
//! the eye: bounce 0 of a cell that straddles a light's edge.
//!
//! A cell of eye directions meets a plane in the quadrilateral of its four corner directions (a
//! central projection maps lines to lines), so the part of it on the light's parallelogram is
//! that quadrilateral clipped to the parallelogram, in the light's own (affine) coordinates, where
//! ratios of areas are preserved. Counting the whole cell for the light where only its centre
//! falls on it overstates pixels at the light's edge (a strip narrower than a cell is missed or
//! taken whole), and spreading its delay over the whole footprint puts light before any point
//! of the light can send it.

use crate::geometry::Vec3;

/// A point of the light's parallelogram `corner + a u + b v`, as (a, b).
type Uv = (f64, f64);

/// The part of one eye cell an area light covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Cover {
    /// Share of the cell's area on the light's plane that lies on the light, in [0, 1].
    pub share: f64,
    /// Nearest and farthest distance from the eye over the covered part, metres.
    pub near_m: f64,
    pub far_m: f64,
}

/// The parallelogram of an area light.
#[derive(Debug, Clone, Copy)]
pub(super) struct LightRect {
    pub corner: Vec3,
    pub u: Vec3,
    pub v: Vec3,
    pub normal: Vec3,
}

impl LightRect {
    /// (a, b) of a point on the plane: the least-squares solution of p - corner = a u + b v.
    fn coordinates(&self, p: Vec3) -> Uv {
        let d = p - self.corner;
        let (uu, uv, vv) = (self.u.dot(self.u), self.u.dot(self.v), self.v.dot(self.v));
        let (du, dv) = (d.dot(self.u), d.dot(self.v));
        let det = uu * vv - uv * uv;
        ((du * vv - dv * uv) / det, (dv * uu - du * uv) / det)
    }

    fn point(&self, (a, b): Uv) -> Vec3 {
        self.corner + self.u * a + self.v * b
    }

    /// What of the cell whose corner directions from `eye` pass through `corner_points` (in
    /// order around the cell: the sample's (-,-), (+,-), (-,+), (+,+)) lies on the light; `None`
    /// when the cell does not reach the light's plane in front of the eye from its front side.
    pub fn cover(&self, eye: Vec3, corner_points: &[Vec3; 4]) -> Option<Cover> {
        let height = self.normal.dot(eye - self.corner);
        if height <= 0.0 {
            return None;
        }
        // Around the cell: (-,-), (+,-), (+,+), (-,+).
        let around = [
            corner_points[0],
            corner_points[1],
            corner_points[3],
            corner_points[2],
        ];
        let mut quad = [(0.0, 0.0); 4];
        for (q, &c) in quad.iter_mut().zip(&around) {
            let d = c - eye;
            let towards = -self.normal.dot(d);
            if towards <= 0.0 {
                return None;
            }
            *q = self.coordinates(eye + d * (height / towards));
        }
        let whole = area(&quad);
        if whole <= 0.0 {
            return None;
        }
        let inside = clip_to_unit_square(&quad);
        if inside.len() < 3 {
            return Some(Cover {
                share: 0.0,
                near_m: f64::INFINITY,
                far_m: f64::INFINITY,
            });
        }
        let on_light: Vec<Vec3> = inside.iter().map(|&p| self.point(p)).collect();
        let far_m = on_light
            .iter()
            .map(|&p| (p - eye).length())
            .fold(0.0, f64::max);
        Some(Cover {
            share: (area(&inside) / whole).min(1.0),
            near_m: distance_to_convex_polygon(eye, &on_light, self.normal),
            far_m,
        })
    }
}

/// Area of a simple polygon in the plane (either orientation).
fn area(poly: &[Uv]) -> f64 {
    let n = poly.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum::<f64>()
        .abs()
}

/// The convex polygon `poly` clipped to [0, 1]^2, one half plane at a time.
fn clip_to_unit_square(poly: &[Uv]) -> Vec<Uv> {
    let mut out = poly.to_vec();
    let half_planes: [fn(Uv) -> f64; 4] = [|p| p.0, |p| 1.0 - p.0, |p| p.1, |p| 1.0 - p.1];
    for inside in half_planes {
        let input = std::mem::take(&mut out);
        for i in 0..input.len() {
            let (a, b) = (input[i], input[(i + 1) % input.len()]);
            let (fa, fb) = (inside(a), inside(b));
            if fa >= 0.0 {
                out.push(a);
            }
            if (fa >= 0.0) != (fb >= 0.0) {
                let t = fa / (fa - fb);
                out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
            }
        }
        if out.is_empty() {
            break;
        }
    }
    out
}

/// Distance from `eye` to the convex polygon `poly` lying in a plane of normal `normal`: to the
/// foot of the perpendicular where it falls inside, else to the nearest edge.
fn distance_to_convex_polygon(eye: Vec3, poly: &[Vec3], normal: Vec3) -> f64 {
    let foot = eye - normal * normal.dot(eye - poly[0]);
    let n = poly.len();
    let turns: Vec<f64> = (0..n)
        .map(|i| normal.dot((poly[(i + 1) % n] - poly[i]).cross(foot - poly[i])))
        .collect();
    if turns.iter().all(|&t| t >= 0.0) || turns.iter().all(|&t| t <= 0.0) {
        return (eye - foot).length();
    }
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let t = ((eye - a).dot(b - a) / (b - a).dot(b - a)).clamp(0.0, 1.0);
            (eye - (a + (b - a) * t)).length()
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_light() -> LightRect {
        // The square [0, 1]^2 at z = 0, facing +z.
        LightRect {
            corner: Vec3::new(0.0, 0.0, 0.0),
            u: Vec3::new(1.0, 0.0, 0.0),
            v: Vec3::new(0.0, 1.0, 0.0),
            normal: Vec3::new(0.0, 0.0, 1.0),
        }
    }

    /// Corner points, in the sample's order, of the square [x0, x1] x [y0, y1] at z = 0.
    fn cell(x0: f64, x1: f64, y0: f64, y1: f64) -> [Vec3; 4] {
        [
            Vec3::new(x0, y0, 0.0),
            Vec3::new(x1, y0, 0.0),
            Vec3::new(x0, y1, 0.0),
            Vec3::new(x1, y1, 0.0),
        ]
    }

    #[test]
    fn a_cell_over_the_edge_covers_its_share_from_the_edge_on() {
        let eye = Vec3::new(0.5, 0.5, 2.0);
        // Half the cell [0.9, 1.1] x [0.4, 0.6] lies past the light's edge x = 1.
        let c = unit_light().cover(eye, &cell(0.9, 1.1, 0.4, 0.6)).unwrap();
        assert!((c.share - 0.5).abs() < 1e-12, "{c:?}");
        // Nearest covered point: (0.9, 0.5); farthest: (1, 0.4) or (1, 0.6).
        let near = (0.4f64 * 0.4 + 4.0).sqrt();
        let far = (0.25f64 + 0.01 + 4.0).sqrt();
        assert!(
            (c.near_m - near).abs() < 1e-12 && (c.far_m - far).abs() < 1e-12,
            "{c:?}"
        );
    }

    #[test]
    fn a_cell_around_the_foot_of_the_eye_is_nearest_at_the_foot() {
        let eye = Vec3::new(0.5, 0.5, 2.0);
        let c = unit_light().cover(eye, &cell(0.4, 0.6, 0.4, 0.6)).unwrap();
        assert_eq!(c.share, 1.0);
        assert!((c.near_m - 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_cell_off_the_light_covers_nothing_and_one_behind_it_is_none() {
        let eye = Vec3::new(0.5, 0.5, 2.0);
        let off = unit_light().cover(eye, &cell(1.2, 1.4, 0.4, 0.6)).unwrap();
        assert_eq!(off.share, 0.0);
        let below = Vec3::new(0.5, 0.5, -2.0);
        assert_eq!(unit_light().cover(below, &cell(0.4, 0.6, 0.4, 0.6)), None);
    }
}
