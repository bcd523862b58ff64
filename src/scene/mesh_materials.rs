//! Which scene material each triangle of a mesh entry takes: the entry's `material` unless an
//! OBJ face's name is mapped by `materials_by_name`, or the first of `material_boxes` that holds
//! the triangle's centroid (in the mesh file's own coordinates) says otherwise.

use super::error::SceneError;
use super::file::MaterialBoxFile;
use super::mesh::MeshData;
use super::source::{Source, vec3};
use crate::geometry::Vec3;
use crate::json_file::JsonPath;
use std::collections::BTreeMap;
use std::path::Path;

/// How a mesh entry assigns materials, its material names already resolved to indices.
pub(super) struct MeshMaterials<'a> {
    pub default: u32,
    pub by_name: &'a BTreeMap<String, String>,
    pub boxes: &'a [MaterialBoxFile],
}

/// The material of each triangle of `mesh`, or `None` when the entry gives only its default
/// (so a mesh without selections is built exactly as before they existed). `resolve` turns a
/// material name at a JSON path into its index. A face name the map lacks, a mapped name no face
/// carries, names for an STL file, or both kinds of selection at once are refused.
pub(super) fn triangle_materials(
    src: &Source,
    path: &JsonPath,
    mesh: &MeshData,
    mesh_path: &Path,
    how: &MeshMaterials,
    resolve: &dyn Fn(&JsonPath, &str) -> Result<u32, SceneError>,
    warnings: &mut Vec<String>,
) -> Result<Option<Vec<u32>>, SceneError> {
    let shown = mesh_path.display();
    match (how.by_name.is_empty(), how.boxes.is_empty()) {
        (true, true) => Ok(None),
        (false, false) => Err(src.error(
            path,
            "give `materials_by_name` or `material_boxes`, not both",
        )),
        (false, true) => by_name(
            src,
            &path.key("materials_by_name"),
            mesh,
            &shown.to_string(),
            how,
            resolve,
        )
        .map(Some),
        (true, false) => {
            let boxes = how
                .boxes
                .iter()
                .enumerate()
                .map(|(k, b)| {
                    let at = path.key("material_boxes").index(k);
                    let (lo, hi) = (vec3(b.min), vec3(b.max));
                    if !(lo.cmple(hi).all()) {
                        return Err(src.error(
                            &at,
                            format!(
                                "the box's `min` {:?} is not below its `max` {:?} on every axis",
                                b.min, b.max
                            ),
                        ));
                    }
                    Ok((lo, hi, resolve(&at.key("material"), &b.material)?))
                })
                .collect::<Result<Vec<_>, _>>()?;
            let mut used = vec![false; boxes.len()];
            let materials = mesh
                .triangles
                .iter()
                .map(|t| {
                    let centroid = (t[0] + t[1] + t[2]) / 3.0;
                    match boxes
                        .iter()
                        .position(|&(lo, hi, _)| inside(centroid, lo, hi))
                    {
                        Some(k) => {
                            used[k] = true;
                            boxes[k].2
                        }
                        None => how.default,
                    }
                })
                .collect();
            for (k, _) in used.iter().enumerate().filter(|(_, u)| !**u) {
                warnings.push(format!(
                    "{}: no triangle of {shown} has its centroid in this box, so it selects nothing",
                    path.key("material_boxes").index(k)
                ));
            }
            Ok(Some(materials))
        }
    }
}

fn inside(p: Vec3, lo: Vec3, hi: Vec3) -> bool {
    p.cmpge(lo).all() && p.cmple(hi).all()
}

fn by_name(
    src: &Source,
    at: &JsonPath,
    mesh: &MeshData,
    shown: &str,
    how: &MeshMaterials,
    resolve: &dyn Fn(&JsonPath, &str) -> Result<u32, SceneError>,
) -> Result<Vec<u32>, SceneError> {
    if mesh.names.is_empty() && mesh.labels.iter().all(Option::is_none) {
        return Err(src.error(at, format!("mesh `{shown}` has no named faces (an STL file has none; an OBJ file names them by `usemtl`, `g` or `o`): select by `material_boxes` instead")));
    }
    let mut material_of_name = Vec::with_capacity(mesh.names.len());
    for n in &mesh.names {
        let Some(material) = how.by_name.get(&n.name) else {
            let mapped: Vec<&str> = how.by_name.keys().map(String::as_str).collect();
            return Err(src.error(at, format!("mesh `{shown}` line {}: `{} {}` names faces that `materials_by_name` does not map (it maps: {}); add it, or leave its faces out of the file", n.line, n.statement, n.name, mapped.join(", "))));
        };
        material_of_name.push(resolve(&at.key(&n.name), material)?);
    }
    if let Some(unused) = how
        .by_name
        .keys()
        .find(|k| !mesh.names.iter().any(|n| &n.name == *k))
    {
        let names: Vec<&str> = mesh.names.iter().map(|n| n.name.as_str()).collect();
        return Err(src.error(
            &at.key(unused),
            format!(
                "no face of mesh `{shown}` is named `{unused}` (its names: {})",
                names.join(", ")
            ),
        ));
    }
    Ok(mesh
        .labels
        .iter()
        .map(|l| l.map_or(how.default, |i| material_of_name[i as usize]))
        .collect())
}
