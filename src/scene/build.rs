//! Turning a parsed scene file into a [`Scene`]: names resolved, transforms applied, units fixed,
//! and every check that needs more than one value at a time.

use super::error::SceneError;
use super::file::*;
use super::mesh::read_mesh;
use super::model::*;
use crate::geometry::{Bvh, Primitive, Shape, Transform, TransformStep, Vec3};
use crate::json_file::{JsonError, JsonPath};
use crate::tprf::{PixelLayout, TimeAxis, Tprf};
use crate::units::{format_bytes, path_m_from_s};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Samples per pixel, bounce layers and seed when neither the scene nor the command line says.
pub const DEFAULT_SAMPLES: u64 = 4096;
pub const DEFAULT_MAX_BOUNCES: usize = 8;
/// Most bounce layers a result may carry; deeper light still counts, in the "beyond" layer.
pub const MAX_BOUNCE_LAYERS: usize = 1000;

/// Where the text came from, to turn a JSON path into a located error.
pub(super) struct Source<'a> {
    pub file: &'a Path,
    pub text: &'a str,
}

impl Source<'_> {
    fn error(&self, path: &JsonPath, message: impl Into<String>) -> SceneError {
        SceneError::Json(JsonError::at(self.file, self.text, path, message))
    }
}

pub(super) fn build(
    file: SceneFile,
    src: &Source,
    bytes: &[u8],
    memory_limit_bytes: u64,
) -> Result<Scene, SceneError> {
    let mut hasher = Sha256::new();
    hasher.update(bytes);
    let root = JsonPath::root();

    let material_names: Vec<String> = file.materials.keys().cloned().collect();
    let materials: Vec<Material> = file.materials.values().map(|m| material(*m)).collect();
    let index_of: BTreeMap<&str, u32> = material_names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i as u32))
        .collect();

    let mut primitives = Vec::new();
    let mut warnings = Vec::new();
    let base_dir = src.file.parent().map(Path::to_path_buf).unwrap_or_default();
    // Primitives made by each shape entry, for regions that refer to shapes by index.
    let mut shape_primitives: Vec<std::ops::Range<u32>> = Vec::with_capacity(file.shapes.len());
    for (i, shape) in file.shapes.iter().enumerate() {
        let first_primitive = primitives.len() as u32;
        let path = root.key("shapes").index(i);
        let material = resolve_material(
            src,
            &path,
            shape_material(shape),
            &index_of,
            &material_names,
        )?;
        let made = shapes_of(src, &path, shape, &base_dir, &mut hasher, &mut warnings)?;
        if !made.iter().all(shape_is_finite) {
            return Err(src.error(&path, "the shape's coordinates overflow to infinity after its transform: use smaller numbers"));
        }
        for s in made {
            primitives.push(Primitive {
                shape: s,
                material,
                emitter: None,
            });
        }
        shape_primitives.push(first_primitive..primitives.len() as u32);
    }

    let mut lights = Vec::new();
    for (i, light_file) in file.lights.iter().enumerate() {
        let path = root.key("lights").index(i);
        let light_index = i as u32;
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
            } => {
                let direction = unit(src, &path.key("direction"), *direction)?;
                if divergence_deg.0 > 90.0 {
                    return Err(src.error(&path.key("divergence_deg"), format!("a laser's divergence is a half-angle of at most 90 degrees, got {}; use a point light for wider emission", divergence_deg.0)));
                }
                let half = divergence_deg.0.to_radians();
                // 1 - cos(d) = 2 sin^2(d / 2) keeps precision for micro-radian beams.
                let one_minus_cos = 2.0 * (0.5 * half).sin().powi(2);
                let intensity = energy_j.0 / (2.0 * PI * one_minus_cos);
                if !intensity.is_finite() {
                    return Err(src.error(
                        &path.key("divergence_deg"),
                        format!("a divergence of {} degrees is too narrow: the beam's intensity overflows f64", divergence_deg.0),
                    ));
                }
                Light::Laser {
                    position: vec3(*position),
                    direction,
                    cos_divergence: half.cos(),
                    intensity_j_per_sr: energy_j.0 / (2.0 * PI * one_minus_cos),
                    emission: emission_of(src, &path, *emission)?,
                }
            }
            LightFile::Area {
                shape,
                radiance,
                energy_j,
                emission,
            } => {
                let shape_path = path.key("shape");
                let material = resolve_material(
                    src,
                    &shape_path,
                    shape_material(shape),
                    &index_of,
                    &material_names,
                )?;
                let parts = shapes_of(
                    src,
                    &shape_path,
                    shape,
                    &base_dir,
                    &mut hasher,
                    &mut warnings,
                )?;
                let (corner, u, v) = match parts.as_slice() {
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
                    (Some(r), None) => r.0,
                    (None, Some(e)) => e.0 / (PI * area_m2),
                    _ => {
                        return Err(src.error(
                            &path,
                            "give exactly one of `radiance` (J m^-2 sr^-1) and `energy_j`",
                        ));
                    }
                };
                let primitive = primitives.len() as u32;
                primitives.push(Primitive {
                    shape: parts[0],
                    material,
                    emitter: Some(light_index),
                });
                Light::Area {
                    primitive,
                    corner,
                    u,
                    v,
                    normal: u.cross(v).normalize(),
                    area_m2,
                    radiance,
                    emission: emission_of(src, &path, *emission)?,
                }
            }
        };
        lights.push(light);
    }

    let defaults = RenderDefaults {
        samples: file.render.samples.unwrap_or(DEFAULT_SAMPLES),
        max_bounces: file.render.max_bounces.unwrap_or(DEFAULT_MAX_BOUNCES),
        seed: file.render.seed.unwrap_or(0),
    };
    if defaults.samples == 0 {
        return Err(src.error(
            &root.key("render").key("samples"),
            "expected at least 1 sample per pixel",
        ));
    }
    if defaults.max_bounces > MAX_BOUNCE_LAYERS {
        return Err(src.error(
            &root.key("render").key("max_bounces"),
            format!(
                "at most {MAX_BOUNCE_LAYERS} bounce layers can be reported separately, got {}",
                defaults.max_bounces
            ),
        ));
    }
    let eye = eye(
        src,
        &root.key("eye"),
        &file.eye,
        defaults.max_bounces,
        memory_limit_bytes,
    )?;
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

/// Resolve the declared regions to primitives and check that each is convex: every vertex of
/// its boundary lies on the inner side of every boundary plane (or on it).
fn regions_of(
    src: &Source,
    declared: &[RegionFile],
    shape_primitives: &[std::ops::Range<u32>],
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

fn shape_is_finite(shape: &Shape) -> bool {
    let finite = |v: Vec3| v.is_finite() && v.abs().max_element() < 1e150;
    match *shape {
        Shape::Triangle { p0, e1, e2 } => finite(p0) && finite(e1) && finite(e2),
        Shape::Parallelogram { corner, u, v } => finite(corner) && finite(u) && finite(v),
        Shape::Sphere { center, radius } => finite(center) && radius.is_finite() && radius < 1e150,
    }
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

/// Refuse a render whose result would not fit in `limit_bytes`; says how much it would need.
pub fn check_memory(
    scene: &Scene,
    file: &Path,
    max_bounces: usize,
    limit_bytes: u64,
) -> Result<(), SceneError> {
    memory_fits(
        file,
        scene.eye.axis.count as u128,
        scene.eye.layout.count() as u128,
        max_bounces,
        limit_bytes,
    )
}

/// The memory check on raw counts, so it can run before anything of that size is allocated.
fn memory_fits(
    file: &Path,
    bins: u128,
    pixels: u128,
    max_bounces: usize,
    limit_bytes: u64,
) -> Result<(), SceneError> {
    let layers = max_bounces.min(MAX_BOUNCE_LAYERS + 1) + 2;
    let needed = Tprf::bytes_needed(bins, pixels, layers - 2);
    if max_bounces > MAX_BOUNCE_LAYERS {
        return Err(SceneError::TooManyLayers {
            file: file.to_path_buf(),
            requested: max_bounces,
            max: MAX_BOUNCE_LAYERS,
        });
    }
    if needed > limit_bytes as u128 {
        return Err(SceneError::TooLarge {
            file: file.to_path_buf(),
            needed: format_bytes(needed.min(u64::MAX as u128) as u64),
            limit: format_bytes(limit_bytes),
            bins: bins.to_string(),
            pixels: pixels.to_string(),
            layers,
        });
    }
    Ok(())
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

fn shape_material(shape: &ShapeFile) -> &str {
    match shape {
        ShapeFile::Quad { material, .. }
        | ShapeFile::Rectangle { material, .. }
        | ShapeFile::Cube { material, .. }
        | ShapeFile::Triangle { material, .. }
        | ShapeFile::Mesh { material, .. }
        | ShapeFile::Sphere { material, .. } => material,
    }
}

fn resolve_material(
    src: &Source,
    shape_path: &JsonPath,
    name: &str,
    index_of: &BTreeMap<&str, u32>,
    names: &[String],
) -> Result<u32, SceneError> {
    index_of.get(name).copied().ok_or_else(|| {
        let known = if names.is_empty() {
            "none (add a `materials` entry)".to_string()
        } else {
            names.join(", ")
        };
        src.error(
            &shape_path.key("material"),
            format!("unknown material `{name}`; the scene defines: {known}"),
        )
    })
}

fn vec3(v: Vec3File) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

fn unit(src: &Source, path: &JsonPath, v: Vec3File) -> Result<Vec3, SceneError> {
    let v = vec3(v);
    let len = v.length();
    if len > 0.0 && len.is_finite() {
        Ok(v / len)
    } else {
        Err(src.error(path, "expected a direction, got a zero-length vector"))
    }
}

fn transform_of(
    src: &Source,
    path: &JsonPath,
    steps: &[TransformStepFile],
) -> Result<Transform, SceneError> {
    let steps: Vec<TransformStep> = steps
        .iter()
        .map(|s| match s {
            TransformStepFile::Translate(t) => TransformStep::Translate(vec3(*t)),
            TransformStepFile::Rotate { axis, angle_deg } => TransformStep::Rotate {
                axis: vec3(*axis),
                angle_deg: *angle_deg,
            },
            TransformStepFile::Scale(ScaleFile::Uniform(s)) => {
                TransformStep::Scale(Vec3::splat(*s))
            }
            TransformStepFile::Scale(ScaleFile::PerAxis(s)) => TransformStep::Scale(vec3(*s)),
            TransformStepFile::LookAt { origin, target, up } => TransformStep::LookAt {
                origin: vec3(*origin),
                target: vec3(*target),
                up: vec3(*up),
            },
        })
        .collect();
    // Build step by step so the error can name the step that fails.
    for k in 0..steps.len() {
        if let Err(e) = Transform::from_steps(&steps[k..=k]) {
            return Err(src.error(&path.key("transform").index(k), e.to_string()));
        }
    }
    Transform::from_steps(&steps).map_err(|e| src.error(&path.key("transform"), e.to_string()))
}

fn parallelogram(t: &Transform, corner: Vec3, u: Vec3, v: Vec3) -> Shape {
    let c = t.point(corner);
    Shape::Parallelogram {
        corner: c,
        u: t.point(corner + u) - c,
        v: t.point(corner + v) - c,
    }
}

/// The primitives one shape entry makes, in world space.
fn shapes_of(
    src: &Source,
    path: &JsonPath,
    shape: &ShapeFile,
    base_dir: &Path,
    hasher: &mut Sha256,
    warnings: &mut Vec<String>,
) -> Result<Vec<Shape>, SceneError> {
    let degenerate = |what: &str| {
        src.error(path, format!("degenerate {what}: it has no area (collinear edges, repeated vertices or a zero scale)"))
    };
    let shapes = match shape {
        ShapeFile::Quad {
            corner,
            edge_u,
            edge_v,
            transform,
            ..
        } => {
            let t = transform_of(src, path, transform)?;
            let s = parallelogram(&t, vec3(*corner), vec3(*edge_u), vec3(*edge_v));
            if s.is_degenerate() {
                return Err(degenerate("quad"));
            }
            vec![s]
        }
        ShapeFile::Rectangle { transform, .. } => {
            let t = transform_of(src, path, transform)?;
            let s = parallelogram(
                &t,
                Vec3::new(-1.0, -1.0, 0.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            );
            if s.is_degenerate() {
                return Err(degenerate("rectangle"));
            }
            vec![s]
        }
        ShapeFile::Cube { transform, .. } => {
            let t = transform_of(src, path, transform)?;
            let (x, y, z) = (Vec3::X * 2.0, Vec3::Y * 2.0, Vec3::Z * 2.0);
            let lo = Vec3::splat(-1.0);
            // Each face with its edges ordered so u x v points outwards.
            let faces = [
                (Vec3::new(-1.0, -1.0, 1.0), x, y),
                (lo, y, x),
                (Vec3::new(1.0, -1.0, -1.0), y, z),
                (lo, z, y),
                (Vec3::new(-1.0, 1.0, -1.0), z, x),
                (lo, x, z),
            ];
            let shapes: Vec<Shape> = faces
                .iter()
                .map(|&(c, u, v)| parallelogram(&t, c, u, v))
                .collect();
            if shapes.iter().any(Shape::is_degenerate) {
                return Err(degenerate("cube"));
            }
            shapes
        }
        ShapeFile::Triangle {
            vertices,
            transform,
            ..
        } => {
            let t = transform_of(src, path, transform)?;
            let [a, b, c] = vertices.map(|v| t.point(vec3(v)));
            let s = Shape::Triangle {
                p0: a,
                e1: b - a,
                e2: c - a,
            };
            if s.is_degenerate() {
                return Err(degenerate("triangle"));
            }
            vec![s]
        }
        ShapeFile::Mesh {
            file, transform, ..
        } => {
            let t = transform_of(src, path, transform)?;
            let mesh_path: PathBuf = base_dir.join(file);
            let data = read_mesh(&mesh_path).map_err(|message| {
                let mesh = mesh_path.display();
                src.error(&path.key("file"), format!("mesh `{mesh}`: {message}"))
            })?;
            hasher.update(&data.bytes);
            let mut shapes = Vec::with_capacity(data.triangles.len());
            let mut skipped = 0;
            for tri in &data.triangles {
                let [a, b, c] = tri.map(|v| t.point(v));
                let s = Shape::Triangle {
                    p0: a,
                    e1: b - a,
                    e2: c - a,
                };
                if s.is_degenerate() || !a.is_finite() || !b.is_finite() || !c.is_finite() {
                    skipped += 1;
                } else {
                    shapes.push(s);
                }
            }
            if skipped > 0 {
                warnings.push(format!(
                    "{path}: skipped {skipped} degenerate or non-finite triangles of {}",
                    mesh_path.display()
                ));
            }
            if shapes.is_empty() {
                return Err(degenerate("mesh (every triangle)"));
            }
            shapes
        }
        ShapeFile::Sphere {
            center,
            radius,
            transform,
            ..
        } => {
            let t = transform_of(src, path, transform)?;
            let Some(scale) = t.uniform_scale() else {
                return Err(src.error(&path.key("transform"), "a sphere allows only rotations, translations and uniform scales (an ellipsoid is not a sphere)"));
            };
            vec![Shape::Sphere {
                center: t.point(vec3(*center)),
                radius: radius.0 * scale,
            }]
        }
    };
    Ok(shapes)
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

fn eye(
    src: &Source,
    path: &JsonPath,
    e: &EyeFile,
    max_bounces: usize,
    memory_limit_bytes: u64,
) -> Result<Eye, SceneError> {
    // Refuse an oversized result before building per-pixel data of that size.
    let pixels: u128 = match &e.field_of_view {
        FieldOfViewFile::Cone { .. } | FieldOfViewFile::Frustum { .. } => 1,
        FieldOfViewFile::ZoneGrid { rows, columns, .. } => rows.0 as u128 * columns.0 as u128,
        FieldOfViewFile::Zones { zones, .. } => zones.len() as u128,
        FieldOfViewFile::Image { width, height, .. } => width.0 as u128 * height.0 as u128,
    };
    memory_fits(
        src.file,
        e.bins.count.0 as u128,
        pixels,
        max_bounces,
        memory_limit_bytes,
    )?;
    let position = vec3(e.position);
    for (name, v) in [
        ("position", Some(e.position)),
        ("look_at", e.look_at),
        ("direction", e.direction),
    ] {
        if let Some(v) = v {
            if v.iter().any(|x| x.abs() > 1e150) {
                return Err(src.error(&path.key(name), "coordinates beyond 1e150 m overflow the eye's geometry in f64: use smaller numbers"));
            }
        }
    }
    let forward = match (e.look_at, e.direction) {
        (Some(target), None) => {
            let d = vec3(target) - position;
            if !(d.length() > 0.0) {
                return Err(src.error(
                    &path.key("look_at"),
                    "`look_at` equals the eye position, so there is no look direction",
                ));
            }
            d.normalize()
        }
        (None, Some(d)) => unit(src, &path.key("direction"), d)?,
        _ => {
            return Err(src.error(
                path,
                "give exactly one of `look_at` (a point) and `direction`",
            ));
        }
    };
    let up_hint = vec3(e.up);
    let right = forward.cross(up_hint);
    if !(right.length() > 1e-9 * up_hint.length()) {
        return Err(src.error(
            &path.key("up"),
            "`up` is zero or parallel to the look direction",
        ));
    }
    let right = right.normalize();
    let up = right.cross(forward);
    let response = match e.response {
        ResponseFile::Flat => Response::Flat,
        ResponseFile::Isotropic => Response::Isotropic,
        ResponseFile::Radiance => Response::Radiance,
    };

    let fov_path = path.key("field_of_view");
    let tan_half = |deg: f64| (0.5 * deg).to_radians().tan();
    let (regions, layout) = match &e.field_of_view {
        FieldOfViewFile::Cone { half_angle_deg } => {
            let a = *half_angle_deg;
            if !(a > 0.0 && a <= 180.0) {
                return Err(src.error(
                    &fov_path.key("half_angle_deg"),
                    format!("expected a cone half-angle in (0, 180] degrees, got {a}"),
                ));
            }
            if response == Response::Flat && a > 90.0 {
                return Err(src.error(&fov_path.key("half_angle_deg"), format!("a flat (cosine-weighted) eye sees only its front hemisphere: the half-angle must be at most 90 degrees, got {a}")));
            }
            (
                vec![Region::Cone {
                    half_angle_rad: a.to_radians(),
                }],
                PixelLayout {
                    width: 1,
                    height: 1,
                    kind: "pixel",
                },
            )
        }
        FieldOfViewFile::Frustum {
            width_deg,
            height_deg,
        } => {
            let (hu, hv) = (tan_half(width_deg.0), tan_half(height_deg.0));
            (
                vec![Region::Rect {
                    u0: -hu,
                    u1: hu,
                    v0: -hv,
                    v1: hv,
                }],
                PixelLayout {
                    width: 1,
                    height: 1,
                    kind: "pixel",
                },
            )
        }
        FieldOfViewFile::ZoneGrid {
            rows,
            columns,
            width_deg,
            height_deg,
        } => {
            let (hu, hv) = (tan_half(width_deg.0), tan_half(height_deg.0));
            (
                grid(columns.0, rows.0, hu, hv),
                PixelLayout {
                    width: columns.0,
                    height: rows.0,
                    kind: "zone",
                },
            )
        }
        FieldOfViewFile::Zones { columns, zones } => {
            if zones.is_empty() {
                return Err(src.error(
                    &fov_path.key("zones"),
                    "the field of view is empty: list at least one zone",
                ));
            }
            if zones.len() % columns.0 != 0 {
                return Err(src.error(
                    &fov_path.key("columns"),
                    format!(
                        "{} zones do not fill rows of {} columns",
                        zones.len(),
                        columns.0
                    ),
                ));
            }
            let mut regions = Vec::new();
            for (k, z) in zones.iter().enumerate() {
                let zp = fov_path.key("zones").index(k);
                for (name, [a, b]) in [("x_deg", z.x_deg), ("y_deg", z.y_deg)] {
                    if !(a < b && a > -90.0 && b < 90.0) {
                        return Err(src.error(&zp.key(name), format!("expected [low, high] with -90 < low < high < 90 degrees, got [{a}, {b}] (an empty or inverted zone)")));
                    }
                }
                let t = |d: f64| d.to_radians().tan();
                regions.push(Region::Rect {
                    u0: t(z.x_deg[0]),
                    u1: t(z.x_deg[1]),
                    v0: t(z.y_deg[0]),
                    v1: t(z.y_deg[1]),
                });
            }
            let height = zones.len() / columns.0;
            (
                regions,
                PixelLayout {
                    width: columns.0,
                    height,
                    kind: "zone",
                },
            )
        }
        FieldOfViewFile::Image {
            width,
            height,
            fov_deg,
            fov_axis,
        } => {
            let (w, h) = (width.0, height.0);
            let t = tan_half(fov_deg.0);
            let aspect = w as f64 / h as f64;
            let along_x = match fov_axis {
                FovAxisFile::X => true,
                FovAxisFile::Y => false,
                FovAxisFile::Smaller => w <= h,
                FovAxisFile::Larger => w >= h,
            };
            let (hu, hv) = if along_x {
                (t, t / aspect)
            } else {
                (t * aspect, t)
            };
            (
                grid(w, h, hu, hv),
                PixelLayout {
                    width: w,
                    height: h,
                    kind: "pixel",
                },
            )
        }
    };

    let bins_path = path.key("bins");
    let b = e.bins;
    let count = b.count.0;
    let axis = match (b.start_s, b.start_m, b.width_s, b.width_m) {
        (None, start_m, None, Some(w)) => TimeAxis::from_path_m(start_m.unwrap_or(0.0), w.0, count),
        (start_s, None, Some(w), None) => TimeAxis::from_path_m(path_m_from_s(start_s.unwrap_or(0.0)), path_m_from_s(w.0), count),
        (Some(_), Some(_), _, _) => return Err(src.error(&bins_path, "give the start once: `start_s` or `start_m`, not both")),
        (_, _, Some(_), Some(_)) => return Err(src.error(&bins_path, "give the width once: `width_s` or `width_m`, not both")),
        (_, _, None, None) => return Err(src.error(&bins_path, "missing the bin width: give `width_s` (seconds) or `width_m` (optical path, metres)")),
        _ => return Err(src.error(&bins_path, "give start and width in the same unit: `start_s` with `width_s`, or `start_m` with `width_m`")),
    };
    if !axis.end_m().is_finite() || axis.width_m <= axis.start_m.abs() * 1e-15 {
        return Err(src.error(
            &bins_path,
            "the bins are too narrow for their start time to be told apart in f64",
        ));
    }
    Ok(Eye {
        position,
        forward,
        right,
        up,
        regions,
        layout,
        response,
        axis,
    })
}

/// `columns x rows` equal rectangles over [-hu, hu] x [-hv, hv], row-major with row 0 at the top.
fn grid(columns: usize, rows: usize, hu: f64, hv: f64) -> Vec<Region> {
    let mut regions = Vec::with_capacity(columns * rows);
    for r in 0..rows {
        for c in 0..columns {
            let u0 = -hu + 2.0 * hu * c as f64 / columns as f64;
            let u1 = -hu + 2.0 * hu * (c + 1) as f64 / columns as f64;
            let v1 = hv - 2.0 * hv * r as f64 / rows as f64;
            let v0 = hv - 2.0 * hv * (r + 1) as f64 / rows as f64;
            regions.push(Region::Rect { u0, u1, v0, v1 });
        }
    }
    regions
}
