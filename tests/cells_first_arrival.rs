//! The cells solver puts no light before it can arrive, on the Cornell box: its area light seen
//! directly (bounce 0), per pixel, from the closed form of what each pixel sees of the light.
//!
//! Every pixel is a rectangle on the eye's film plane; the light's rectangle projects onto that
//! plane as a convex quadrilateral. Their intersection, mapped back onto the light, is exactly
//! the part of the light the pixel sees (nothing stands between the eye and the light), so:
//! - a pixel's bounce 0 is the light's radiance times the intersection's share of the pixel;
//! - its earliest bounce-0 arrival is the eye's distance to that part of the light;
//! - and no light at all reaches any pixel before the eye's distance to the whole light, since
//!   a scattered path eye -> x -> ... -> light is at least |eye - light point| long.

mod common;

use common::load;
use tprf::geometry::Vec3;
use tprf::render::{Method, RenderSettings, render};
use tprf::scene::{Light, Region, Scene};
use tprf::tprf::Tprf;

type P2 = (f64, f64);

/// The part of convex polygon `poly` (counter-clockwise or clockwise) inside the rectangle
/// [u0, u1] x [v0, v1] (Sutherland-Hodgman against its four edges).
fn clip_to_rect(poly: &[P2], (u0, u1, v0, v1): (f64, f64, f64, f64)) -> Vec<P2> {
    let mut out = poly.to_vec();
    // Each half plane as: inside(p) >= 0, linear in p.
    let planes: [Box<dyn Fn(P2) -> f64>; 4] = [
        Box::new(move |p: P2| p.0 - u0),
        Box::new(move |p: P2| u1 - p.0),
        Box::new(move |p: P2| p.1 - v0),
        Box::new(move |p: P2| v1 - p.1),
    ];
    for f in &planes {
        let input = std::mem::take(&mut out);
        for i in 0..input.len() {
            let (a, b) = (input[i], input[(i + 1) % input.len()]);
            let (fa, fb) = (f(a), f(b));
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

fn area(poly: &[P2]) -> f64 {
    let n = poly.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum::<f64>()
        .abs()
}

/// The smallest distance from `e` to the convex planar polygon `poly` (3D vertices in order).
fn distance_to_polygon(e: Vec3, poly: &[Vec3]) -> f64 {
    let normal = (poly[1] - poly[0]).cross(poly[2] - poly[0]).normalize();
    let foot = e - normal * normal.dot(e - poly[0]);
    let n = poly.len();
    let inside_sign = (0..n).map(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        normal.dot((b - a).cross(foot - a))
    });
    let signs: Vec<f64> = inside_sign.collect();
    if signs.iter().all(|&s| s >= 0.0) || signs.iter().all(|&s| s <= 0.0) {
        return (e - foot).length();
    }
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let t = ((e - a).dot(b - a) / (b - a).dot(b - a)).clamp(0.0, 1.0);
            (e - (a + (b - a) * t)).length()
        })
        .fold(f64::INFINITY, f64::min)
}

/// What each pixel of `scene`'s eye sees of its one area light: the share of the pixel, and the
/// eye's distance to the part seen (infinite when it sees none).
fn light_seen_per_pixel(scene: &Scene) -> (f64, Vec<(f64, f64)>, f64) {
    let eye = &scene.eye;
    let [light] = &scene.lights[..] else {
        panic!("one light expected")
    };
    let Light::Area {
        corner,
        u,
        v,
        normal,
        radiance,
        ..
    } = *light
    else {
        panic!("an area light expected")
    };
    let corners = [corner, corner + u, corner + u + v, corner + v];
    let e = eye.position;
    let to_film = |p: Vec3| {
        let d = p - e;
        let depth = d.dot(eye.forward);
        assert!(depth > 0.0, "the light is in front of the eye");
        (d.dot(eye.right) / depth, d.dot(eye.up) / depth)
    };
    // A film point back onto the light's plane, along the eye's ray through it.
    let to_light = |(fu, fv): P2| {
        let d = eye.forward + eye.right * fu + eye.up * fv;
        e + d * (normal.dot(corner - e) / normal.dot(d))
    };
    let projected: Vec<P2> = corners.iter().map(|&c| to_film(c)).collect();
    let per_pixel = eye
        .regions
        .iter()
        .map(|r| {
            let Region::Rect { u0, u1, v0, v1 } = *r else {
                panic!("rectangular pixels expected")
            };
            let seen = clip_to_rect(&projected, (u0, u1, v0, v1));
            if seen.len() < 3 || area(&seen) == 0.0 {
                return (0.0, f64::INFINITY);
            }
            let share = area(&seen) / ((u1 - u0) * (v1 - v0));
            let on_light: Vec<Vec3> = seen.iter().map(|&p| to_light(p)).collect();
            (share, distance_to_polygon(e, &on_light))
        })
        .collect();
    (radiance, per_pixel, distance_to_polygon(e, &corners))
}

/// The Cornell box's bounces 0 and 1 by the cells solver, at 16 x 16 eye directions per pixel,
/// rendered once for both tests.
fn cornell_bounces_0_and_1() -> &'static Tprf {
    static RESULT: std::sync::OnceLock<Tprf> = std::sync::OnceLock::new();
    RESULT.get_or_init(|| render_bounces_0_and_1(16))
}

fn render_bounces_0_and_1(eye_grid: usize) -> Tprf {
    let scene = load("scenes/cornell-box.json");
    let settings = RenderSettings {
        cell_size_m: 0.125,
        eye_grid,
        max_bounces: 1,
        last_bounce: Some(1),
        ..Default::default()
    };
    render(&scene, Method::Cells, &settings, &|_| {})
        .expect("cells render")
        .0
}

#[test]
fn no_light_arrives_before_it_can_on_the_cornell_box() {
    let scene = load("scenes/cornell-box.json");
    let (_, per_pixel, nearest_m) = light_seen_per_pixel(&scene);
    assert!((nearest_m - 3.8302).abs() < 1e-4, "{nearest_m}");
    let axis = scene.eye.axis;
    let t = cornell_bounces_0_and_1();
    let count = axis.count;
    let end_of = |bin: usize| axis.start_m + (bin + 1) as f64 * axis.width_m;
    let mut checked_bins = 0;
    for (p, &(_, first_m)) in per_pixel.iter().enumerate() {
        for bin in (0..count).take_while(|&b| end_of(b) <= first_m) {
            let v = t.layers[0][p * count + bin];
            assert!(
                v == 0.0,
                "pixel {p}: bounce 0 has {v:e} in the bin ending at {:.4} m, before the light it \
                 sees is {first_m:.4} m away",
                end_of(bin)
            );
            checked_bins += 1;
        }
        for bin in (0..count).take_while(|&b| end_of(b) <= nearest_m) {
            let v = t.total[p * count + bin];
            assert!(
                v == 0.0,
                "pixel {p}: {v:e} in the bin ending at {:.4} m, before any light can arrive \
                 ({nearest_m:.4} m)",
                end_of(bin)
            );
        }
    }
    assert!(checked_bins > 0);
}

#[test]
fn the_light_seen_directly_has_its_closed_form_energy() {
    let scene = load("scenes/cornell-box.json");
    let (radiance, per_pixel, _) = light_seen_per_pixel(&scene);
    let count = scene.eye.axis.count;
    let t = cornell_bounces_0_and_1();
    let pixel_sum = |p: usize| t.layers[0][p * count..(p + 1) * count].iter().sum::<f64>();
    let exact: f64 = per_pixel.iter().map(|&(share, _)| radiance * share).sum();
    let cells: f64 = (0..per_pixel.len()).map(pixel_sum).sum();
    eprintln!(
        "bounce 0: cells {cells:.6e}, closed form {exact:.6e} ({:+.3}%)",
        100.0 * (cells / exact - 1.0)
    );
    // What is left is the cells' film area measured on the light's plane instead (a projective
    // map, not affine, across a cell of 1/16 of a pixel): 0.03% in the worst pixel measured.
    // (Counting whole cells, the light's edge rows gave +1.3% in its 4 middle pixels.)
    for (p, &(share, _)) in per_pixel.iter().enumerate() {
        let exact = radiance * share;
        if share == 0.0 {
            assert_eq!(pixel_sum(p), 0.0, "pixel {p} does not see the light");
        } else {
            assert!(
                (pixel_sum(p) / exact - 1.0).abs() < 1e-3,
                "pixel {p} sees {share:.4} of its area on the light: cells {:e}, closed form \
                 {exact:e}",
                pixel_sum(p)
            );
        }
    }
    assert!((cells / exact - 1.0).abs() < 3e-4);
}
