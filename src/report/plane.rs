//! The analytic reference: recognise the co-located plane of docs/ground-truths.md in a scene and
//! evaluate its closed form on the scene's bins.

use super::{Reference, ReferenceError};
use crate::geometry::Shape;
use crate::render::analytic;
use crate::scene::{Emission, Light, Material, Region, Response, Scene};
use crate::tprf::TimeAxis;
use crate::units::path_m_from_s;

/// What `--reference analytic` can do, for error messages.
const COVERED: &str = "analytic references exist only for the plane case (one Lambertian quad in a plane z = const, \
one point light at the eye, the eye looking straight at the plane through a cone field of view \
that the quad covers, flat or isotropic response)";

/// The closed form for `scene` if it is the plane case, else an error saying why not and what to
/// pass instead.
pub fn plane_reference(scene: &Scene) -> Result<Reference, ReferenceError> {
    let not = |why: String| {
        ReferenceError::NotAnalytic(format!(
            "{COVERED}, and this scene is not: {why}; pass a reference FILE instead, written by \
             `tprf render SCENE --samples N -o FILE.json` (or add --write-reference FILE.json)"
        ))
    };
    let [primitive] = scene.primitives.as_slice() else {
        return Err(not(format!(
            "it has {} shapes, not one",
            scene.primitives.len()
        )));
    };
    let Shape::Parallelogram { corner, u, v } = primitive.shape else {
        return Err(not("its shape is not a quad".to_string()));
    };
    let Material::Lambertian { albedo } = scene.materials[primitive.material as usize] else {
        return Err(not("its surface is not Lambertian".to_string()));
    };
    let cross = u.cross(v);
    let normal = cross.normalize();
    if normal.z.abs() < 1.0 - 1e-12 {
        return Err(not("its quad is not in a plane z = const".to_string()));
    }
    let [light] = scene.lights.as_slice() else {
        return Err(not(format!(
            "it has {} lights, not one",
            scene.lights.len()
        )));
    };
    let Light::Point {
        position,
        intensity_j_per_sr,
        emission,
    } = *light
    else {
        return Err(not("its light is not a point light".to_string()));
    };
    let Emission::Impulse { delay_s } = emission else {
        return Err(not("its light's emission is not an impulse".to_string()));
    };
    let eye = &scene.eye;
    let h = eye.position.z - corner.z;
    if h == 0.0 {
        return Err(not("the eye is in the plane".to_string()));
    }
    if (position - eye.position).length() > 1e-9 * h.abs() {
        return Err(not("its light is not at the eye".to_string()));
    }
    if eye.forward.z * -h.signum() < 1.0 - 1e-12 {
        return Err(not(
            "the eye does not look straight at the plane".to_string()
        ));
    }
    let half_angle = match eye.regions.as_slice() {
        [Region::Cone { half_angle_rad }] => *half_angle_rad,
        _ => return Err(not("the eye's field of view is not one cone".to_string())),
    };
    if half_angle >= 0.5 * std::f64::consts::PI {
        return Err(not(
            "the eye's cone reaches the horizon (half-angle 90 degrees or more)".to_string(),
        ));
    }
    // The closed form is for an infinite plane: the quad must hold the whole footprint of the cone.
    let radius = h.abs() * half_angle.tan();
    let d = eye.position - corner;
    let area = cross.length();
    let (a, b) = (d.cross(v).dot(normal) / area, u.cross(d).dot(normal) / area);
    let margin = (a.min(1.0 - a) * area / v.length()).min(b.min(1.0 - b) * area / u.length());
    if margin < radius {
        return Err(not(format!(
            "its quad does not cover the cone's footprint (a disk of radius {radius:.4} m)"
        )));
    }
    // A delayed pulse arrives later by the delay: evaluate on bins shifted back by it.
    let axis = eye.axis;
    let shifted = TimeAxis::from_path_m(
        axis.start_m - path_m_from_s(delay_s),
        axis.width_m,
        axis.count,
    );
    let (values, kind) = match eye.response {
        Response::Flat => (
            analytic::plane_flat(&shifted, albedo, intensity_j_per_sr, h.abs(), half_angle),
            "flat",
        ),
        Response::Isotropic => (
            analytic::plane_isotropic(&shifted, albedo, intensity_j_per_sr, h.abs(), half_angle),
            "isotropic",
        ),
        Response::Radiance => {
            return Err(not(
                "its eye's response is radiance (closed forms are for flat and isotropic)"
                    .to_string(),
            ));
        }
    };
    let zeros = vec![0.0; values.len()];
    let mut layers = vec![Some(zeros); 5];
    layers[1] = Some(values.clone());
    Ok(Reference {
        description: format!(
            "closed form of the co-located plane, docs/ground-truths.md ({kind} eye, albedo {albedo}, height {} m, {} degree cone)",
            h.abs(),
            (half_angle.to_degrees() * 1e4).round() / 1e4
        ),
        total: values,
        layers,
        method: None,
        seed: None,
        noise_rel_l1: None,
        total_std_error: None,
        warnings: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    const PLANE: &str = include_str!("../../scenes/plane.json");

    fn parse(text: &str) -> Scene {
        crate::scene::parse(Path::new("plane.json"), text).unwrap()
    }

    #[test]
    fn the_plane_scene_gets_its_closed_form_as_bounce_one() {
        let scene = parse(PLANE);
        let r = plane_reference(&scene).unwrap();
        let truth = analytic::plane_flat(
            &scene.eye.axis,
            0.5,
            1.0 / (4.0 * std::f64::consts::PI),
            1.0,
            60f64.to_radians(),
        );
        assert_eq!(r.total, truth);
        assert_eq!(r.layers[1].as_deref(), Some(truth.as_slice()));
        assert!(r.layers[2].as_ref().unwrap().iter().all(|&v| v == 0.0));
    }

    #[test]
    fn other_scenes_are_refused_with_the_reason() {
        let cases = [
            (
                PLANE.replace(
                    "\"edge_u\": [40, 0, 0], \"edge_v\": [0, 40, 0]",
                    "\"edge_u\": [2, 0, 0], \"edge_v\": [0, 2, 0]",
                ),
                "does not cover the cone's footprint",
            ),
            (
                PLANE.replace("\"response\": \"flat\"", "\"response\": \"radiance\""),
                "response is radiance",
            ),
            (
                PLANE.replace(
                    "\"position\": [0, 0, 1], \"energy_j\"",
                    "\"position\": [0.5, 0, 1], \"energy_j\"",
                ),
                "light is not at the eye",
            ),
            (
                PLANE.replace("\"direction\": [0, 0, -1]", "\"direction\": [0, 0.1, -1]"),
                "does not look straight at the plane",
            ),
        ];
        for (text, why) in cases {
            assert_ne!(text, PLANE, "the case for `{why}` did not change the scene");
            let err = plane_reference(&parse(&text)).unwrap_err().to_string();
            assert!(err.contains(why), "{err}");
            assert!(err.starts_with(COVERED), "{err}");
        }
    }
}
