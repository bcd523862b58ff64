//! Point-to-polygon form factors: the share of a Lambertian polygon's radiosity that arrives as
//! irradiance at a point, exact for planar polygons (Lambert's contour integral).
//!
//! Exact rather than the centre-to-centre estimate A cos cos / (pi r^2), which grows without bound
//! for patches that touch (the 1/r^2 near a corner); this one stays at most 1.

use crate::geometry::Vec3;

/// The point-to-point kernel cos cos / r^2 (the unnormalised dot products over r^4) between
/// `x` on a surface facing `n` and `y` on one facing `m`: zero where either faces away.
pub fn point_kernel(x: Vec3, n: Vec3, y: Vec3, m: Vec3) -> f64 {
    let d = y - x;
    let r2 = d.length_squared();
    n.dot(d).max(0.0) * m.dot(-d).max(0.0) / (r2 * r2)
}

/// The kernel-weighted sums (of 1 and of the distance) from `x` (facing `n`) over the points
/// `ys` (facing `m`): their ratio is the distance light from those points travels on average.
pub fn weighted_distance_sums(x: Vec3, n: Vec3, ys: &[Vec3], m: Vec3) -> (f64, f64) {
    ys.iter().fold((0.0, 0.0), |(weight, weighted), &y| {
        let k = point_kernel(x, n, y, m);
        (weight + k, weighted + k * (y - x).length())
    })
}

/// Form factor from the point `x` with unit normal `n` to the planar polygon `vertices`: the
/// irradiance at `x` per unit radiosity of the polygon. The part of the polygon behind the
/// point's tangent plane is clipped away first.
pub fn point_to_polygon(x: Vec3, n: Vec3, vertices: &[Vec3]) -> f64 {
    // Clipping adds at most one vertex per crossing edge pair; patches have 3 or 4 vertices, so
    // a stack buffer serves them and only larger polygons allocate.
    let mut stack = [Vec3::ZERO; 8];
    let mut heap = Vec::new();
    let buffer: &mut [Vec3] = if vertices.len() + 2 <= stack.len() {
        &mut stack
    } else {
        heap.resize(vertices.len() + 2, Vec3::ZERO);
        &mut heap
    };
    let count = clip_to_front(x, n, vertices, buffer);
    let clipped = &buffer[..count];
    if count < 3 {
        return 0.0;
    }
    let mut sum = 0.0;
    for k in 0..count {
        let a = clipped[k] - x;
        let b = clipped[(k + 1) % count] - x;
        let cross = a.cross(b);
        let len = cross.length();
        if len == 0.0 {
            continue;
        }
        let angle = len.atan2(a.dot(b));
        sum += angle * n.dot(cross) / len;
    }
    // Lambert: F = (1 / 2 pi) sum of angle_e (n . unit normal of edge e's plane); the sign
    // follows the winding, which depends on which side the polygon is seen from.
    (sum / (2.0 * std::f64::consts::PI)).abs().min(1.0)
}

/// Sutherland-Hodgman against the half-space `n . (p - x) >= 0`; returns the vertex count.
fn clip_to_front(x: Vec3, n: Vec3, vertices: &[Vec3], out: &mut [Vec3]) -> usize {
    let height = |p: Vec3| n.dot(p - x);
    let mut count = 0;
    for k in 0..vertices.len() {
        let (p, q) = (vertices[k], vertices[(k + 1) % vertices.len()]);
        let (hp, hq) = (height(p), height(q));
        if hp >= 0.0 && count < out.len() {
            out[count] = p;
            count += 1;
        }
        if (hp >= 0.0) != (hq >= 0.0) && count < out.len() {
            let t = hp / (hp - hq);
            out[count] = p + (q - p) * t;
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disc of radius a at height h above the point, facing it: F = a^2 / (a^2 + h^2).
    /// A square approximates the disc; use a 64-gon.
    #[test]
    fn a_coaxial_disc_has_the_textbook_form_factor() {
        let (a, h) = (0.7f64, 1.3f64);
        let poly: Vec<Vec3> = (0..64)
            .map(|k| {
                let phi = 2.0 * std::f64::consts::PI * k as f64 / 64.0;
                Vec3::new(a * phi.cos(), a * phi.sin(), h)
            })
            .collect();
        let f = point_to_polygon(Vec3::ZERO, Vec3::Z, &poly);
        // The inscribed 64-gon has area (64/2) sin(2 pi / 64) a^2 of the disc's pi a^2.
        let disc = a * a / (a * a + h * h);
        assert!((f / disc - 1.0).abs() < 2e-3, "{f} vs {disc}");
    }

    /// An infinite-looking plane through the point's horizon covers half the hemisphere's
    /// projected area only if it is perpendicular; a huge wall touching the point gives 1/2.
    #[test]
    fn a_wall_at_a_corner_stays_bounded() {
        let big = 1e4;
        let wall = [
            Vec3::new(0.0, -big, 0.0),
            Vec3::new(0.0, big, 0.0),
            Vec3::new(0.0, big, big),
            Vec3::new(0.0, -big, big),
        ];
        // Point on the floor right at the corner line, facing up: the wall fills half the sky.
        let f = point_to_polygon(Vec3::new(1e-12, 0.0, 0.0), Vec3::Z, &wall);
        assert!((f - 0.5).abs() < 1e-3, "{f}");
        // Behind the point's tangent plane: nothing.
        let below: Vec<Vec3> = wall
            .iter()
            .map(|p| Vec3::new(p.x + 1.0, p.y, -p.z - 1.0))
            .collect();
        assert_eq!(point_to_polygon(Vec3::ZERO, Vec3::Z, &below), 0.0);
    }
}
