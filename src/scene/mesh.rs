//! Triangle meshes from OBJ (via tobj) and STL (ASCII or binary, via stl_io) files, with the
//! name each OBJ face carries (its `usemtl` material, else its group or object) and its line.

use crate::geometry::Vec3;
use std::collections::BTreeMap;
use std::path::Path;

/// Triangles of a mesh file, in the file's coordinates, the names its faces carry, and the
/// file's bytes (for the scene hash).
pub struct MeshData {
    pub triangles: Vec<[Vec3; 3]>,
    /// For each triangle, the index in `names` of its face's name; `None` for an unnamed face
    /// and for every face of an STL file (which has no names).
    pub labels: Vec<Option<u32>>,
    pub names: Vec<FaceName>,
    pub bytes: Vec<u8>,
}

/// A name faces of an OBJ file carry, and the statement that first gave it to a face.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceName {
    pub name: String,
    /// `usemtl`, `g` or `o`.
    pub statement: &'static str,
    /// 1-based line of that statement.
    pub line: usize,
}

/// The largest mesh file read: far beyond any mesh the renderer handles in memory (a binary
/// STL of 1 GiB is 20 million triangles), so a link to a device or a runaway file is refused
/// before it is read.
pub const MAX_MESH_BYTES: u64 = 1 << 30;

/// Read a mesh, choosing the format by extension (`.obj`, `.stl`, any case). Only a regular
/// file is read (a FIFO would hang, a device never end).
pub fn read_mesh(path: &Path) -> Result<MeshData, String> {
    use crate::files::{InputError, read_input};
    let bytes = read_input(path, "mesh file", MAX_MESH_BYTES, true).map_err(|e| match e {
        InputError::Read { source, .. } => format!("cannot read the file: {source}"),
        other => other.problem(),
    })?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let (triangles, labels, names) = match ext.as_deref() {
        Some("obj") => {
            check_obj_statements(&bytes)?;
            let triangles = read_obj(&bytes)?;
            let (labels, names) = obj_face_names(&bytes, triangles.len())?;
            (triangles, labels, names)
        }
        Some("stl") => {
            let triangles = read_stl(&bytes)?;
            check_stl_vertices(&triangles)?;
            let labels = vec![None; triangles.len()];
            (triangles, labels, Vec::new())
        }
        _ => return Err("unknown mesh format: expected a file ending in .obj or .stl".to_string()),
    };
    if triangles.is_empty() {
        return Err("the mesh has no triangles".to_string());
    }
    Ok(MeshData {
        triangles,
        labels,
        names,
        bytes,
    })
}

/// The name each triangle of an OBJ file carries, found by reading its statements in order as
/// tobj does: a face of `k` vertices gives `k - 2` triangles (a fan), which tobj returns in file
/// order. `triangles` is how many tobj read; a different count is refused rather than guessed.
fn obj_face_names(
    bytes: &[u8],
    triangles: usize,
) -> Result<(Vec<Option<u32>>, Vec<FaceName>), String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("the OBJ file is not UTF-8: {e}"))?;
    let mut names: Vec<FaceName> = Vec::new();
    let mut index_of: BTreeMap<String, u32> = BTreeMap::new();
    let mut labels = Vec::with_capacity(triangles);
    // The name statements in effect: (name, statement, line).
    let mut group: Option<(&str, &'static str, usize)> = None;
    let mut material: Option<(&str, &'static str, usize)> = None;
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        let mut words = line.split_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        let rest = line[keyword.len()..].trim();
        match keyword {
            "o" => group = (!rest.is_empty()).then_some((rest, "o", k + 1)),
            "g" => group = (!rest.is_empty()).then_some((rest, "g", k + 1)),
            "usemtl" => material = Some((rest, "usemtl", k + 1)),
            "f" => {
                let label = material.or(group).map(|(name, statement, line)| {
                    *index_of.entry(name.to_string()).or_insert_with(|| {
                        names.push(FaceName {
                            name: name.to_string(),
                            statement,
                            line,
                        });
                        names.len() as u32 - 1
                    })
                });
                let corners = words.count();
                labels.extend(std::iter::repeat_n(label, corners.saturating_sub(2)));
            }
            _ => {}
        }
    }
    if labels.len() != triangles {
        return Err(format!(
            "cannot tell which name each face carries: the faces give {} triangles but {triangles} were read",
            labels.len()
        ));
    }
    Ok((labels, names))
}

/// What tobj would pass over in silence, refused with its line: a face of fewer than three
/// vertices (tobj drops it, so a truncated file would lose faces unnoticed) and a vertex with a
/// NaN or infinite coordinate (which would otherwise surface as a "degenerate" triangle).
fn check_obj_statements(bytes: &[u8]) -> Result<(), String> {
    // Not UTF-8 is reported by the name pass with its position; nothing to check here then.
    let Ok(text) = std::str::from_utf8(bytes) else {
        return Ok(());
    };
    let mut vertices = 0usize;
    for (k, line) in text.lines().enumerate() {
        let number = k + 1;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                vertices += 1;
                for (axis, word) in ["x", "y", "z"].iter().zip(words.by_ref().take(3)) {
                    // A word that is not a number is tobj's to refuse.
                    let Ok(value) = word.parse::<f64>() else {
                        continue;
                    };
                    let what = if value.is_nan() {
                        "a NaN"
                    } else if value.is_infinite() {
                        "an infinite"
                    } else {
                        continue;
                    };
                    return Err(format!(
                        "line {number}: vertex {vertices} has {what} coordinate ({axis} = {word}); every coordinate must be a finite number"
                    ));
                }
            }
            Some("f") => {
                let corners = words.count();
                if corners < 3 {
                    let noun = if corners == 1 { "vertex" } else { "vertices" };
                    return Err(format!(
                        "line {number}: a face of {corners} {noun}; a face needs at least 3 (is the file cut short?)"
                    ));
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// An STL vertex with a NaN or infinite coordinate, named by its facet (STL has no lines).
fn check_stl_vertices(triangles: &[[Vec3; 3]]) -> Result<(), String> {
    for (facet, corners) in triangles.iter().enumerate() {
        for (corner, v) in corners.iter().enumerate() {
            if !v.is_finite() {
                let what = if v.is_nan() { "a NaN" } else { "an infinite" };
                return Err(format!(
                    "facet {}: vertex {} has {what} coordinate ({}, {}, {}); every coordinate must be a finite number",
                    facet + 1,
                    corner + 1,
                    v.x,
                    v.y,
                    v.z
                ));
            }
        }
    }
    Ok(())
}

fn read_obj(bytes: &[u8]) -> Result<Vec<[Vec3; 3]>, String> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    // Materials do not matter here (the scene assigns one): answer every mtllib with an empty set.
    let (models, _) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &options, |_| {
        Ok(Default::default())
    })
    .map_err(|e| format!("not a valid OBJ file: {e}"))?;
    let mut triangles = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let vertex = |i: u32| -> Result<Vec3, String> {
            let k = 3 * i as usize;
            m.positions
                .get(k..k + 3)
                .map(|p| Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
                .ok_or_else(|| {
                    format!(
                        "OBJ object `{}` refers to vertex {} which does not exist",
                        model.name,
                        i + 1
                    )
                })
        };
        for face in m.indices.chunks(3) {
            if let [a, b, c] = *face {
                triangles.push([vertex(a)?, vertex(b)?, vertex(c)?]);
            }
        }
    }
    Ok(triangles)
}

fn read_stl(bytes: &[u8]) -> Result<Vec<[Vec3; 3]>, String> {
    let mesh = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
        .map_err(|e| format!("not a valid STL file: {e}"))?;
    let vertex = |i: usize| -> Result<Vec3, String> {
        let v = mesh
            .vertices
            .get(i)
            .ok_or_else(|| format!("STL face refers to vertex {i} which does not exist"))?;
        Ok(Vec3::new(v[0] as f64, v[1] as f64, v[2] as f64))
    };
    mesh.faces
        .iter()
        .map(|f| {
            Ok([
                vertex(f.vertices[0])?,
                vertex(f.vertices[1])?,
                vertex(f.vertices[2])?,
            ])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_quads_are_triangulated() {
        let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
        let tris = read_obj(obj).unwrap();
        assert_eq!(tris.len(), 2);
        assert_eq!(tris[0][1], Vec3::new(1.0, 0.0, 0.0));
    }

    #[test]
    fn ascii_and_binary_stl_give_the_same_triangle() {
        let ascii = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let mut binary = vec![0u8; 80];
        binary.extend_from_slice(&1u32.to_le_bytes());
        for x in [
            0.0f32, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        ] {
            binary.extend_from_slice(&x.to_le_bytes());
        }
        binary.extend_from_slice(&[0, 0]);
        let a = read_stl(ascii).unwrap();
        let b = read_stl(&binary).unwrap();
        assert_eq!(a, b);
        assert_eq!(a[0][2], Vec3::new(0.0, 1.0, 0.0));
    }

    #[test]
    fn short_faces_and_non_finite_vertices_are_named_with_their_line() {
        let err = check_obj_statements(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2\n").unwrap_err();
        assert!(err.starts_with("line 5: a face of 2 vertices"), "{err}");
        let err = check_obj_statements(b"v 0 0 0\nv 1 0 0\nv 0 -inf 0\n").unwrap_err();
        assert!(
            err.starts_with("line 3: vertex 3 has an infinite coordinate (y = -inf)"),
            "{err}"
        );
        let err = check_obj_statements(b"# c\nv NaN 0 0\n").unwrap_err();
        assert!(
            err.starts_with("line 2: vertex 1 has a NaN coordinate (x = NaN)"),
            "{err}"
        );
        assert!(check_obj_statements(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").is_ok());
        let nan = [[Vec3::ZERO, Vec3::X, Vec3::new(0.0, f64::NAN, 0.0)]];
        assert!(
            check_stl_vertices(&nan)
                .unwrap_err()
                .contains("facet 1: vertex 3 has a NaN")
        );
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(read_obj(b"f 1 2 3\n").is_err());
        assert!(read_stl(b"solid x\nfacet nonsense").is_err());
    }

    #[test]
    fn obj_faces_carry_their_material_else_their_group() {
        let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
f 1 2 3\n\
g table\nf 1 2 3 4\n\
usemtl wood\ng object\nf 1 3 4\n\
usemtl paint\nf 2 3 4\n";
        let tris = read_obj(obj).unwrap();
        let (labels, names) = obj_face_names(obj, tris.len()).unwrap();
        let name = |l: Option<u32>| l.map(|i| names[i as usize].name.as_str());
        let got: Vec<_> = labels.iter().map(|&l| name(l)).collect();
        assert_eq!(
            got,
            [
                None,
                Some("table"),
                Some("table"),
                Some("wood"),
                Some("paint")
            ]
        );
        let wood = &names[labels[3].unwrap() as usize];
        assert_eq!((wood.statement, wood.line), ("usemtl", 8));
    }
}
