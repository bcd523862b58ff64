//! Triangle meshes from OBJ (via tobj) and STL (ASCII or binary, via stl_io) files.

use crate::geometry::Vec3;
use std::path::Path;

/// Triangles of a mesh file, in the file's coordinates, and the file's bytes (for the scene hash).
pub struct MeshData {
    pub triangles: Vec<[Vec3; 3]>,
    pub bytes: Vec<u8>,
}

/// Read a mesh, choosing the format by extension (`.obj`, `.stl`, any case).
pub fn read_mesh(path: &Path) -> Result<MeshData, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read the file: {e}"))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let triangles = match ext.as_deref() {
        Some("obj") => read_obj(&bytes)?,
        Some("stl") => read_stl(&bytes)?,
        _ => return Err("unknown mesh format: expected a file ending in .obj or .stl".to_string()),
    };
    if triangles.is_empty() {
        return Err("the mesh has no triangles".to_string());
    }
    Ok(MeshData { triangles, bytes })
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
    fn garbage_is_an_error_not_a_panic() {
        assert!(read_obj(b"f 1 2 3\n").is_err());
        assert!(read_stl(b"solid x\nfacet nonsense").is_err());
    }
}
