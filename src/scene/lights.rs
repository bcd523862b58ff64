//! Lights: a scene file's point lights, lasers and area lights turned into [`Light`]s, each with
//! its intensity or radiance from what the file gives and its emission in time checked.

use super::error::SceneError;
use super::file::*;
use super::model::{Emission, Light};
use super::shapes::Parts;
use super::source::{Source, unit, vec3};
use crate::geometry::{Primitive, Shape};
use crate::json_file::JsonPath;
use std::f64::consts::PI;

/// Every light in file order; an area light also adds its emitting primitive to `parts`.
pub(super) fn lights_of(parts: &mut Parts, lights: &[LightFile]) -> Result<Vec<Light>, SceneError> {
    let mut made = Vec::with_capacity(lights.len());
    for (i, light_file) in lights.iter().enumerate() {
        let path = JsonPath::root().key("lights").index(i);
        let src = parts.src;
        let light = match light_file {
            LightFile::Point {
                position,
                energy_j,
                intensity_j_per_sr,
                emission,
            } => {
                let intensity = match (energy_j, intensity_j_per_sr) {
                    (Some(e), None) => e.0 / (4.0 * PI),
                    (None, Some(i)) => i.0,
                    _ => return Err(src.error(
                        &path,
                        "give exactly one of `energy_j` (pulse energy, J) and `intensity_j_per_sr`",
                    )),
                };
                Light::Point {
                    position: vec3(*position),
                    intensity_j_per_sr: intensity,
                    emission: emission_of(src, &path, *emission)?,
                }
            }
            LightFile::Laser {
                position,
                direction,
                divergence_deg,
                energy_j,
                emission,
            } => laser(
                src,
                &path,
                *position,
                *direction,
                divergence_deg.0,
                energy_j.0,
                *emission,
            )?,
            LightFile::Area {
                shape,
                radiance,
                energy_j,
                emission,
            } => area_light(
                parts,
                &path,
                i as u32,
                shape,
                (radiance.map(|r| r.0), energy_j.map(|e| e.0)),
                *emission,
            )?,
        };
        made.push(light);
    }
    Ok(made)
}

/// A beam of half-angle `divergence_deg` carrying `energy_j` evenly over its solid angle.
fn laser(
    src: &Source,
    path: &JsonPath,
    position: Vec3File,
    direction: Vec3File,
    divergence_deg: f64,
    energy_j: f64,
    emission: EmissionFile,
) -> Result<Light, SceneError> {
    let direction = unit(src, &path.key("direction"), direction)?;
    if divergence_deg > 90.0 {
        return Err(src.error(&path.key("divergence_deg"), format!("a laser's divergence is a half-angle of at most 90 degrees, got {divergence_deg}; use a point light for wider emission")));
    }
    let half = divergence_deg.to_radians();
    // 1 - cos(d) = 2 sin^2(d / 2) keeps precision for micro-radian beams.
    let one_minus_cos = 2.0 * (0.5 * half).sin().powi(2);
    let intensity = energy_j / (2.0 * PI * one_minus_cos);
    if !intensity.is_finite() {
        return Err(src.error(
            &path.key("divergence_deg"),
            format!("a divergence of {divergence_deg} degrees is too narrow: the beam's intensity overflows f64"),
        ));
    }
    Ok(Light::Laser {
        position: vec3(position),
        direction,
        cos_divergence: half.cos(),
        intensity_j_per_sr: intensity,
        emission: emission_of(src, path, emission)?,
    })
}

/// A flat emitter (a quad or rectangle) of uniform radiance, given as `radiance` or as the
/// `energy_j` it sends into its hemisphere; the shape joins the scene as primitive `light_index`
/// emits.
fn area_light(
    parts: &mut Parts,
    path: &JsonPath,
    light_index: u32,
    shape: &ShapeFile,
    (radiance, energy_j): (Option<f64>, Option<f64>),
    emission: EmissionFile,
) -> Result<Light, SceneError> {
    let src = parts.src;
    let shape_path = path.key("shape");
    let (material, made) = parts.shape(&shape_path, shape)?;
    let made = made.shapes;
    let (corner, u, v) = match made.as_slice() {
        [Shape::Parallelogram { corner, u, v }] => (*corner, *u, *v),
        _ => {
            return Err(src.error(
                &shape_path,
                "an area light's shape must be a `quad` or a `rectangle`",
            ));
        }
    };
    let area_m2 = u.cross(v).length();
    let radiance = match (radiance, energy_j) {
        (Some(r), None) => r,
        (None, Some(e)) => e / (PI * area_m2),
        _ => {
            return Err(src.error(
                path,
                "give exactly one of `radiance` (J m^-2 sr^-1) and `energy_j`",
            ));
        }
    };
    let primitive = parts.primitives.len() as u32;
    parts.primitives.push(Primitive {
        shape: made[0],
        material,
        emitter: Some(light_index),
    });
    Ok(Light::Area {
        primitive,
        corner,
        u,
        v,
        normal: u.cross(v).normalize(),
        area_m2,
        radiance,
        emission: emission_of(src, path, emission)?,
    })
}

fn emission_of(
    src: &Source,
    light_path: &JsonPath,
    e: EmissionFile,
) -> Result<Emission, SceneError> {
    let path = light_path.key("emission");
    let e = match e {
        EmissionFile::Impulse { delay_s } => Emission::Impulse { delay_s },
        EmissionFile::Rect { start_s, width_s } => Emission::Rect {
            start_s,
            width_s: width_s.0,
        },
        EmissionFile::Gaussian { center_s, fwhm_s } => Emission::Gaussian {
            center_s,
            fwhm_s: fwhm_s.0,
        },
    };
    let (lo, hi) = e.support_s();
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(src.error(&path, "emission times must be finite"));
    }
    Ok(e)
}
