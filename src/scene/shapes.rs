//! Shape entries turned into world-space primitives: the material named, the transform applied,
//! meshes read and hashed, degenerate shapes refused. Area lights make their emitter here too.

use super::error::SceneError;
use super::file::*;
use super::mesh::read_mesh;
use super::mesh_materials::{MeshMaterials, triangle_materials};
use super::source::{Source, vec3};
use crate::geometry::{Primitive, Shape, Transform, TransformStep, Vec3};
use crate::json_file::JsonPath;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// What the shapes and lights add up to while a scene is built: the primitives, the hash of the
/// scene and its meshes, and warnings.
pub(super) struct Parts<'a> {
    pub src: &'a Source<'a>,
    /// Mesh paths are relative to the scene file's folder.
    base_dir: PathBuf,
    pub hasher: Sha256,
    pub warnings: Vec<String>,
    material_index: MaterialIndex<'a>,
    pub primitives: Vec<Primitive>,
}

impl<'a> Parts<'a> {
    /// No primitives yet; `hasher` has already seen the scene file, `material_names` are the
    /// materials shapes may name, in index order.
    pub(super) fn new(src: &'a Source<'a>, hasher: Sha256, material_names: &'a [String]) -> Self {
        Parts {
            src,
            base_dir: src.file.parent().map(Path::to_path_buf).unwrap_or_default(),
            hasher,
            warnings: Vec::new(),
            material_index: MaterialIndex::new(material_names),
            primitives: Vec::new(),
        }
    }

    /// The shape entry at `path` as geometry (meshes read and hashed), with its material's index
    /// and, for a mesh that selects materials by name or box, each primitive's own.
    pub(super) fn shape(
        &mut self,
        path: &JsonPath,
        shape: &ShapeFile,
    ) -> Result<(u32, Made), SceneError> {
        let material =
            self.material_index
                .resolve(self.src, path, material_and_transform(shape).0)?;
        let made = shapes_of(
            self.src,
            path,
            shape,
            material,
            &self.material_index,
            &self.base_dir,
            &mut self.hasher,
            &mut self.warnings,
        )?;
        Ok((material, made))
    }
}

/// Add every shape entry's primitives; returns the primitives each entry made, for regions that
/// refer to shapes by index.
pub(super) fn add_shapes(
    parts: &mut Parts,
    shapes: &[ShapeFile],
) -> Result<Vec<Range<u32>>, SceneError> {
    let mut shape_primitives = Vec::with_capacity(shapes.len());
    for (i, shape) in shapes.iter().enumerate() {
        let first_primitive = parts.primitives.len() as u32;
        let path = JsonPath::root().key("shapes").index(i);
        let (material, made) = parts.shape(&path, shape)?;
        if !made.shapes.iter().all(shape_is_finite) {
            return Err(parts.src.error(&path, "the shape's coordinates overflow to infinity after its transform: use smaller numbers"));
        }
        for (k, s) in made.shapes.into_iter().enumerate() {
            parts.primitives.push(Primitive {
                shape: s,
                material: made.materials.as_ref().map_or(material, |m| m[k]),
                emitter: None,
            });
        }
        shape_primitives.push(first_primitive..parts.primitives.len() as u32);
    }
    Ok(shape_primitives)
}

fn shape_is_finite(shape: &Shape) -> bool {
    let finite = |v: Vec3| v.is_finite() && v.abs().max_element() < 1e150;
    match *shape {
        Shape::Triangle { p0, e1, e2 } => finite(p0) && finite(e1) && finite(e2),
        Shape::Parallelogram { corner, u, v } => finite(corner) && finite(u) && finite(v),
        Shape::Sphere { center, radius } => finite(center) && radius.is_finite() && radius < 1e150,
    }
}

/// The two fields every shape entry has: the material it names and its transform.
fn material_and_transform(shape: &ShapeFile) -> (&str, &[TransformStepFile]) {
    match shape {
        ShapeFile::Quad {
            material,
            transform,
            ..
        }
        | ShapeFile::Rectangle {
            material,
            transform,
        }
        | ShapeFile::Cube {
            material,
            transform,
        }
        | ShapeFile::Triangle {
            material,
            transform,
            ..
        }
        | ShapeFile::Mesh {
            material,
            transform,
            ..
        }
        | ShapeFile::Sphere {
            material,
            transform,
            ..
        } => (material, transform),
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
        self.resolve_at(src, &shape_path.key("material"), name)
    }

    /// The index of material `name`, the value at `value_path`.
    fn resolve_at(
        &self,
        src: &Source,
        value_path: &JsonPath,
        name: &str,
    ) -> Result<u32, SceneError> {
        self.index_of.get(name).copied().ok_or_else(|| {
            let known = if self.names.is_empty() {
                "none (add a `materials` entry)".to_string()
            } else {
                self.names.join(", ")
            };
            src.error(
                value_path,
                format!("unknown material `{name}`; the scene defines: {known}"),
            )
        })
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

/// The primitives a shape entry makes, and for a mesh that selects materials, each one's own.
pub(super) struct Made {
    pub shapes: Vec<Shape>,
    pub materials: Option<Vec<u32>>,
}

impl From<Vec<Shape>> for Made {
    fn from(shapes: Vec<Shape>) -> Self {
        Made {
            shapes,
            materials: None,
        }
    }
}

/// The primitives one shape entry makes, in world space; `material` is the entry's own.
#[allow(clippy::too_many_arguments)]
fn shapes_of(
    src: &Source,
    path: &JsonPath,
    shape: &ShapeFile,
    material: u32,
    material_index: &MaterialIndex,
    base_dir: &Path,
    hasher: &mut Sha256,
    warnings: &mut Vec<String>,
) -> Result<Made, SceneError> {
    let t = transform_of(src, path, material_and_transform(shape).1)?;
    // A single flat primitive, refused if it has no area.
    let flat = |s: Shape, what: &str| {
        if s.is_degenerate() {
            Err(degenerate(src, path, what))
        } else {
            Ok(vec![s])
        }
    };
    let shapes = match shape {
        ShapeFile::Quad {
            corner,
            edge_u,
            edge_v,
            ..
        } => flat(
            parallelogram(&t, vec3(*corner), vec3(*edge_u), vec3(*edge_v)),
            "quad",
        ),
        ShapeFile::Rectangle { .. } => flat(
            parallelogram(
                &t,
                Vec3::new(-1.0, -1.0, 0.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            ),
            "rectangle",
        ),
        ShapeFile::Cube { .. } => {
            let faces = cube_faces(&t);
            if faces.iter().any(Shape::is_degenerate) {
                return Err(degenerate(src, path, "cube"));
            }
            Ok(faces)
        }
        ShapeFile::Triangle { vertices, .. } => {
            flat(triangle(vertices.map(|v| t.point(vec3(v)))), "triangle")
        }
        ShapeFile::Mesh {
            file,
            materials_by_name,
            material_boxes,
            ..
        } => {
            let how = MeshMaterials {
                default: material,
                by_name: materials_by_name,
                boxes: material_boxes,
            };
            let resolve = |at: &JsonPath, name: &str| material_index.resolve_at(src, at, name);
            let mesh_path = base_dir.join(file);
            // A mesh may give each triangle its own material, so it is made whole here.
            let made = mesh_triangles(src, path, &t, &mesh_path, &how, &resolve, hasher, warnings)?;
            if let Some(resolved) = outside_scene_folder(base_dir, &mesh_path) {
                warnings.push(format!(
                    "{}: the mesh `{file}` is outside the scene's folder: it resolved to {}",
                    path.key("file"),
                    resolved.display()
                ));
            }
            return Ok(made);
        }
        ShapeFile::Sphere { center, radius, .. } => {
            let Some(scale) = t.uniform_scale() else {
                return Err(src.error(&path.key("transform"), "a sphere allows only rotations, translations and uniform scales (an ellipsoid is not a sphere)"));
            };
            Ok(vec![Shape::Sphere {
                center: t.point(vec3(*center)),
                radius: radius.0 * scale,
            }])
        }
    };
    shapes.map(Made::from)
}

/// Where a mesh outside the scene's folder resolved (through `..`, an absolute path or a link):
/// allowed, since meshes are shared between scenes, but said, so that a scene reaching elsewhere
/// is seen before it is trusted.
fn outside_scene_folder(base_dir: &Path, mesh_path: &Path) -> Option<PathBuf> {
    let folder = if base_dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        base_dir
    };
    let folder = std::fs::canonicalize(folder).ok()?;
    let resolved = std::fs::canonicalize(mesh_path).ok()?;
    (!resolved.starts_with(&folder)).then_some(resolved)
}

fn degenerate(src: &Source, path: &JsonPath, what: &str) -> SceneError {
    src.error(
        path,
        format!(
            "degenerate {what}: it has no area (collinear edges, repeated vertices or a zero scale)"
        ),
    )
}

fn parallelogram(t: &Transform, corner: Vec3, u: Vec3, v: Vec3) -> Shape {
    let c = t.point(corner);
    Shape::Parallelogram {
        corner: c,
        u: t.point(corner + u) - c,
        v: t.point(corner + v) - c,
    }
}

fn triangle([a, b, c]: [Vec3; 3]) -> Shape {
    Shape::Triangle {
        p0: a,
        e1: b - a,
        e2: c - a,
    }
}

/// Mitsuba's cube [-1, 1]^3 under `t`, as six faces.
fn cube_faces(t: &Transform) -> Vec<Shape> {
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
    faces
        .iter()
        .map(|&(c, u, v)| parallelogram(t, c, u, v))
        .collect()
}

/// The triangles of the mesh file `mesh_path` under `t` with the materials `how` gives them,
/// its bytes added to the scene's hash. Degenerate or non-finite triangles are skipped with a
/// warning; a mesh of nothing else is an error.
#[allow(clippy::too_many_arguments)]
fn mesh_triangles(
    src: &Source,
    path: &JsonPath,
    t: &Transform,
    mesh_path: &Path,
    how: &MeshMaterials,
    resolve: &dyn Fn(&JsonPath, &str) -> Result<u32, SceneError>,
    hasher: &mut Sha256,
    warnings: &mut Vec<String>,
) -> Result<Made, SceneError> {
    let data = read_mesh(mesh_path).map_err(|message| {
        let mesh = mesh_path.display();
        src.error(&path.key("file"), format!("mesh `{mesh}`: {message}"))
    })?;
    hasher.update(&data.bytes);
    let selected = triangle_materials(src, path, &data, mesh_path, how, resolve, warnings)?;
    let mut shapes = Vec::with_capacity(data.triangles.len());
    let mut materials = Vec::new();
    let mut skipped = 0;
    for (k, tri) in data.triangles.iter().enumerate() {
        let corners = tri.map(|v| t.point(v));
        let s = triangle(corners);
        if s.is_degenerate() || !corners.iter().all(|v| v.is_finite()) {
            skipped += 1;
        } else {
            shapes.push(s);
            if let Some(m) = &selected {
                materials.push(m[k]);
            }
        }
    }
    if skipped > 0 {
        warnings.push(format!(
            "{path}: skipped {skipped} degenerate or non-finite triangles of {}",
            mesh_path.display()
        ));
    }
    if shapes.is_empty() {
        return Err(degenerate(src, path, "mesh (every triangle)"));
    }
    Ok(Made {
        shapes,
        materials: selected.map(|_| materials),
    })
}
