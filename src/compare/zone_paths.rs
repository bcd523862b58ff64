//! The mean path of each zone's direct return, by casting a grid of rays through the zone: what
//! a change of the eye's pose or of the scene's geometry does to when a zone's light arrives,
//! for fitting a sensor's mounting (and the scene's placement) once across a posed sweep.
//!
//! A zone's direct (one-bounce) return from surface point x, seen along eye direction w, carries
//! the eye's weight for w times, per point or laser light at l that sees x, the light's
//! intensity times cos(n, x->l) / |x - l|^2 (the Lambertian surface's irradiance; its 1/pi and
//! albedo are the same for a zone's neighbouring rays and cancel in the mean, which is all that
//! is taken). Its path is |x - eye| + |x - l|. The mean over the zone is the weighted mean of
//! those paths: the first moment of the zone's one-bounce TPRF, to the accuracy of the grid.
//! Area lights are not taken (a posed sweep's emitter rides with the sensor, a point).

use crate::geometry::{Ray, Vec3, surface_offset};
use crate::render::eye_direction;
use crate::scene::{Light, Scene};

/// Rays per zone side: a 16 x 16 grid puts the mean path of a zone 10 degrees wide on a plane
/// within a few micrometres of its integral (the integrand is smooth, the midpoint rule's error
/// falls as the grid squared).
pub const GRID: usize = 16;

/// The weighted mean two-way path (metres) of each of the eye's zones, first bounce only; NaN
/// for a zone none of whose rays returns light.
pub fn mean_direct_paths(scene: &Scene, grid: usize) -> Vec<f64> {
    let eye = &scene.eye;
    eye.regions
        .iter()
        .map(|region| {
            let (mut weighted, mut total) = (0.0, 0.0);
            for i in 0..grid {
                for j in 0..grid {
                    let (u1, u2) = (
                        (i as f64 + 0.5) / grid as f64,
                        (j as f64 + 0.5) / grid as f64,
                    );
                    let sample = eye_direction(eye, region, u1, u2);
                    let ray = Ray::new(eye.position, sample.direction);
                    let Some(hit) = scene.closest_hit(&ray, f64::INFINITY) else {
                        continue;
                    };
                    let point = ray.at(hit.t);
                    // The side the eye sees.
                    let normal = if hit.normal.dot(sample.direction) < 0.0 {
                        hit.normal
                    } else {
                        -hit.normal
                    };
                    for light in &scene.lights {
                        let Some((at, intensity)) = point_source(light, point) else {
                            continue;
                        };
                        let to_light = at - point;
                        let distance = to_light.length();
                        if !(distance > 0.0) {
                            continue;
                        }
                        let cos = normal.dot(to_light) / distance;
                        if cos <= 0.0 {
                            continue;
                        }
                        let offset = surface_offset(point);
                        let shadow = Ray::new(point + normal * offset, to_light / distance);
                        if scene.occluded(&shadow, distance - 2.0 * offset) {
                            continue;
                        }
                        let w = sample.weight * intensity * cos / (distance * distance);
                        weighted += w * (hit.t + distance);
                        total += w;
                    }
                }
            }
            if total > 0.0 {
                weighted / total
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// Where a point or laser light is and its intensity towards `point`; None for area lights and
/// for a laser whose cone misses the point.
fn point_source(light: &Light, point: Vec3) -> Option<(Vec3, f64)> {
    match *light {
        Light::Point {
            position,
            intensity_j_per_sr,
            ..
        } => Some((position, intensity_j_per_sr)),
        Light::Laser {
            position,
            direction,
            cos_divergence,
            intensity_j_per_sr,
            ..
        } => {
            let towards = (point - position).normalize();
            (towards.dot(direction) >= cos_divergence).then_some((position, intensity_j_per_sr))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A co-located point light and a narrow on-axis zone over a plane at height h: the mean
    /// path is 2 h / cos over the zone, close to 2 h for a small zone. Over a wide zone the
    /// closed form of the weighted mean is checked against a fine numerical quadrature done
    /// here independently (in polar angle, with the flat response's cos^4 weight).
    #[test]
    fn a_plane_under_a_cone_gives_the_closed_form_mean_path() {
        let h = 0.25;
        let text = format!(
            r#"{{"materials": {{"m": {{"type": "lambertian", "albedo": 0.5}}}},
            "shapes": [{{"type": "quad", "corner": [-10, -10, 0], "edge_u": [20, 0, 0], "edge_v": [0, 20, 0], "material": "m"}}],
            "lights": [{{"type": "point", "position": [0, 0, {h}], "energy_j": 1}}],
            "eye": {{"position": [0, 0, {h}], "direction": [0, 0, -1], "up": [0, 1, 0],
              "field_of_view": {{"type": "cone", "half_angle_deg": 20}}, "response": "flat",
              "bins": {{"start_m": 0, "width_m": 0.001, "count": 10}}}}}}"#
        );
        let scene = crate::scene::parse(std::path::Path::new("cone.json"), &text).unwrap();
        let got = mean_direct_paths(&scene, 64)[0];
        // Direction at polar angle a: distance h / cos a, path 2 h / cos a; the flat response
        // samples cos-weighted (cos a sin a da), the light gives cos a / (h / cos a)^2. Weight
        // per da: cos^4 a sin a, path 2 h / cos a.
        let half = 20f64.to_radians();
        let n = 200_000;
        let (mut num, mut den) = (0.0, 0.0);
        for k in 0..n {
            let a = (k as f64 + 0.5) / n as f64 * half;
            let w = a.cos().powi(4) * a.sin();
            num += w * 2.0 * h / a.cos();
            den += w;
        }
        let want = num / den;
        // The eye's cone sampling maps the square onto the cone non-uniformly; a 64 x 64
        // midpoint grid is within 1e-6 relative of the integral here.
        assert!(
            (got - want).abs() < 1e-6 * want,
            "mean path {got} m, closed form {want} m"
        );
    }
}
