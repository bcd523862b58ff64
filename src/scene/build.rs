//! Turning a parsed scene file into a [`Scene`]: materials named, shapes made into primitives,
//! regions checked, the memory a result needs, and every check that needs more than one value at
//! a time. The lights and the eye have files of their own.

use super::error::SceneError;
use super::eye::eye;
use super::file::*;
use super::lights::lights_of;
use super::mesh::read_mesh;
use super::model::*;
use crate::geometry::{Bvh, Primitive, Shape, Transform, TransformStep, Vec3};
use crate::json_file::{JsonError, JsonPath};
use crate::tprf::Tprf;
use crate::units::format_bytes;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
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
    pub(super) fn error(&self, path: &JsonPath, message: impl Into<String>) -> SceneError {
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
    let material_names: Vec<String> = file.materials.keys().cloned().collect();
    let materials: Vec<Material> = file.materials.values().map(|m| material(*m)).collect();
    let mut parts = Parts {
        src,
        base_dir: src.file.parent().map(Path::to_path_buf).unwrap_or_default(),
        hasher,
        warnings: Vec::new(),
        material_index: MaterialIndex::new(&material_names),
        primitives: Vec::new(),
    };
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

/// What the shapes and lights add up to while a scene is built: the primitives, the hash of the
/// scene and its meshes, and warnings.
pub(super) struct Parts<'a> {
    pub src: &'a Source<'a>,
    /// Mesh paths are relative to the scene file's folder.
    base_dir: PathBuf,
    hasher: Sha256,
    warnings: Vec<String>,
    material_index: MaterialIndex<'a>,
    pub primitives: Vec<Primitive>,
}

impl Parts<'_> {
    /// The shape entry at `path` as geometry (meshes read and hashed), with its material's index.
    pub(super) fn shape(
        &mut self,
        path: &JsonPath,
        shape: &ShapeFile,
    ) -> Result<(u32, Vec<Shape>), SceneError> {
        let material = self
            .material_index
            .resolve(self.src, path, shape_material(shape))?;
        let made = shapes_of(
            self.src,
            path,
            shape,
            &self.base_dir,
            &mut self.hasher,
            &mut self.warnings,
        )?;
        Ok((material, made))
    }
}

/// Add every shape entry's primitives; returns the primitives each entry made, for regions that
/// refer to shapes by index.
fn add_shapes(
    parts: &mut Parts,
    shapes: &[ShapeFile],
) -> Result<Vec<std::ops::Range<u32>>, SceneError> {
    let mut shape_primitives = Vec::with_capacity(shapes.len());
    for (i, shape) in shapes.iter().enumerate() {
        let first_primitive = parts.primitives.len() as u32;
        let path = JsonPath::root().key("shapes").index(i);
        let (material, made) = parts.shape(&path, shape)?;
        if !made.iter().all(shape_is_finite) {
            return Err(parts.src.error(&path, "the shape's coordinates overflow to infinity after its transform: use smaller numbers"));
        }
        for s in made {
            parts.primitives.push(Primitive {
                shape: s,
                material,
                emitter: None,
            });
        }
        shape_primitives.push(first_primitive..parts.primitives.len() as u32);
    }
    Ok(shape_primitives)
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
pub(super) fn memory_fits(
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

/// Material names to their indices, for shapes that name their material.
struct MaterialIndex<'a> {
    names: &'a [String],
    index_of: BTreeMap<&'a str, u32>,
}

impl<'a> MaterialIndex<'a> {
    fn new(names: &'a [String]) -> Self {
        let index_of = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_str(), i as u32))
            .collect();
        MaterialIndex { names, index_of }
    }

    /// The index of material `name`, named by the shape at `shape_path`.
    fn resolve(&self, src: &Source, shape_path: &JsonPath, name: &str) -> Result<u32, SceneError> {
        self.index_of.get(name).copied().ok_or_else(|| {
            let known = if self.names.is_empty() {
                "none (add a `materials` entry)".to_string()
            } else {
                self.names.join(", ")
            };
            src.error(
                &shape_path.key("material"),
                format!("unknown material `{name}`; the scene defines: {known}"),
            )
        })
    }
}

pub(super) fn vec3(v: Vec3File) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

pub(super) fn unit(src: &Source, path: &JsonPath, v: Vec3File) -> Result<Vec3, SceneError> {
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
