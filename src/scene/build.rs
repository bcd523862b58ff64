//! Turning a parsed scene file into a [`Scene`]: the top of the scene builder, which calls the
//! shapes, the lights and the eye (each in a file of its own), fills in the render defaults and
//! checks the regions.

use super::error::SceneError;
use super::eye::eye;
use super::file::*;
use super::lights::lights_of;
use super::memory::MAX_BOUNCE_LAYERS;
use super::model::*;
use super::shapes::{Parts, add_shapes};
use super::source::Source;
use crate::geometry::{Bvh, Primitive, Shape, Vec3};
use crate::json_file::JsonPath;
use sha2::{Digest, Sha256};
use std::ops::Range;

/// Samples per pixel, bounce layers and seed when neither the scene nor the command line says.
pub const DEFAULT_SAMPLES: u64 = 4096;
pub const DEFAULT_MAX_BOUNCES: usize = 8;

pub(super) fn build(
    file: SceneFile,
    src: &Source,
    bytes: &[u8],
    memory_limit_bytes: u64,
) -> Result<Scene, SceneError> {
    let mut hasher = Sha256::new();
    hasher.update(bytes);
    let material_names: Vec<String> = file.materials.keys().cloned().collect();
    let materials: Vec<Material> = file.materials.values().map(|m| material(*m)).collect();
    let mut parts = Parts::new(src, hasher, &material_names);
    let shape_primitives = add_shapes(&mut parts, &file.shapes)?;
    let lights = lights_of(&mut parts, &file.lights)?;
    let defaults = render_defaults(src, &file.render)?;
    let eye = eye(
        src,
        &JsonPath::root().key("eye"),
        &file.eye,
        defaults.max_bounces,
        memory_limit_bytes,
    )?;
    let Parts {
        hasher,
        mut warnings,
        primitives,
        ..
    } = parts;
    if lights.is_empty() {
        warnings.push("the scene has no lights, so every bin will be zero".to_string());
    }

    let traced: Vec<u32> = (0..primitives.len() as u32)
        .filter(|&i| materials[primitives[i as usize].material as usize] != Material::Virtual)
        .collect();
    let bvh = Bvh::build(&primitives, traced);
    let sha256 = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let (regions, primitive_regions) =
        regions_of(src, &file.regions, &shape_primitives, &primitives)?;
    Ok(Scene {
        regions,
        primitive_regions,
        description: file.description,
        materials,
        material_names,
        primitives,
        lights,
        eye,
        defaults,
        sha256,
        warnings,
        bvh,
    })
}

/// The scene's `render` section with the defaults filled in, checked.
fn render_defaults(src: &Source, render: &RenderFile) -> Result<RenderDefaults, SceneError> {
    let path = JsonPath::root().key("render");
    let defaults = RenderDefaults {
        samples: render.samples.unwrap_or(DEFAULT_SAMPLES),
        max_bounces: render.max_bounces.unwrap_or(DEFAULT_MAX_BOUNCES),
        seed: render.seed.unwrap_or(0),
    };
    if defaults.samples == 0 {
        return Err(src.error(&path.key("samples"), "expected at least 1 sample per pixel"));
    }
    if defaults.max_bounces > MAX_BOUNCE_LAYERS {
        return Err(src.error(
            &path.key("max_bounces"),
            format!(
                "at most {MAX_BOUNCE_LAYERS} bounce layers can be reported separately, got {}",
                defaults.max_bounces
            ),
        ));
    }
    Ok(defaults)
}

/// Resolve the declared regions to primitives and check that each is convex: every vertex of
/// its boundary lies on the inner side of every boundary plane (or on it).
fn regions_of(
    src: &Source,
    declared: &[RegionFile],
    shape_primitives: &[Range<u32>],
    primitives: &[Primitive],
) -> Result<(Vec<ConvexRegion>, Vec<Vec<u32>>), SceneError> {
    let mut regions = Vec::new();
    let mut primitive_regions = vec![Vec::new(); primitives.len()];
    for (r, region) in declared.iter().enumerate() {
        let path = JsonPath::root().key("regions").index(r);
        let mut members = Vec::new();
        for (k, &shape) in region.shapes.iter().enumerate() {
            let Some(range) = shape_primitives.get(shape) else {
                return Err(src.error(
                    &path.key("shapes").index(k),
                    format!(
                        "region `{}` names shape {shape}, but the scene has {} shapes",
                        region.name,
                        shape_primitives.len()
                    ),
                ));
            };
            members.extend(range.clone());
        }
        if members.len() < 2 {
            return Err(src.error(
                &path.key("shapes"),
                format!(
                    "region `{}` needs at least two bounding shapes",
                    region.name
                ),
            ));
        }
        // Convexity: the centroid of all boundary vertices is inside; each boundary plane must
        // have every boundary vertex on the centroid's side.
        let vertices: Vec<Vec3> = members
            .iter()
            .flat_map(|&p| shape_vertices(&primitives[p as usize].shape))
            .collect();
        let centroid = vertices.iter().copied().sum::<Vec3>() / vertices.len() as f64;
        let scale = vertices
            .iter()
            .map(|v| (*v - centroid).length())
            .fold(0.0, f64::max);
        for &p in &members {
            let Some((point, normal)) = plane_of(&primitives[p as usize].shape) else {
                return Err(src.error(
                    &path.key("shapes"),
                    format!(
                        "region `{}` is bounded by a sphere; regions need flat boundaries",
                        region.name
                    ),
                ));
            };
            let inward = if normal.dot(centroid - point) >= 0.0 {
                normal
            } else {
                -normal
            };
            if let Some(v) = vertices
                .iter()
                .find(|v| inward.dot(**v - point) < -1e-9 * scale)
            {
                return Err(src.error(
                    &path,
                    format!(
                        "region `{}` is not convex: the boundary point ({:.4}, {:.4}, {:.4}) lies outside the plane of primitive {p}",
                        region.name, v.x, v.y, v.z
                    ),
                ));
            }
        }
        for &p in &members {
            primitive_regions[p as usize].push(r as u32);
        }
        regions.push(ConvexRegion {
            name: region.name.clone(),
            primitives: members,
        });
    }
    Ok((regions, primitive_regions))
}

fn shape_vertices(shape: &Shape) -> Vec<Vec3> {
    match *shape {
        Shape::Triangle { p0, e1, e2 } => vec![p0, p0 + e1, p0 + e2],
        Shape::Parallelogram { corner, u, v } => {
            vec![corner, corner + u, corner + v, corner + u + v]
        }
        Shape::Sphere { center, .. } => vec![center],
    }
}

fn plane_of(shape: &Shape) -> Option<(Vec3, Vec3)> {
    match *shape {
        Shape::Triangle { p0, e1, e2 } => Some((p0, e1.cross(e2).normalize())),
        Shape::Parallelogram { corner, u, v } => Some((corner, u.cross(v).normalize())),
        Shape::Sphere { .. } => None,
    }
}

fn material(m: MaterialFile) -> Material {
    match m {
        MaterialFile::Lambertian { albedo } => Material::Lambertian { albedo: albedo.0 },
        MaterialFile::Mirror { reflectance } => Material::Mirror {
            reflectance: reflectance.0,
        },
        MaterialFile::Absorber {} => Material::Absorber,
        MaterialFile::Virtual {} => Material::Virtual,
    }
}
