//! Meshes with several materials: a hand-written OBJ of two groups (`tests/meshes/
//! table-and-plate.obj`: a table at z = 0 and a plate 0.5 m above it) with its groups mapped to
//! two materials renders as the same parts written as two separate quads; an STL with a box
//! selecting the plate does too. The plate's light comes back with 1.0-1.15 m of path, the
//! table's from 2 m on, so each material's share is read from its own time window.

mod common;

use std::path::PathBuf;
use tprf::scene::Scene;

const TABLE_ALBEDO: f64 = 0.3;
const PLATE_ALBEDO: f64 = 0.9;

fn scene_file() -> PathBuf {
    common::repo_path("tests/inline-mesh-scene.json")
}

/// A scene over the two parts given by `shapes`, seen from 1 m above the table's centre.
fn scene_text(shapes: &str) -> String {
    format!(
        r#"{{
  "materials": {{
    "wood": {{ "type": "lambertian", "albedo": {TABLE_ALBEDO} }},
    "white": {{ "type": "lambertian", "albedo": {PLATE_ALBEDO} }},
    "black": {{ "type": "absorber" }}
  }},
  "shapes": [ {shapes} ],
  "lights": [ {{ "type": "point", "position": [0, 0, 1], "energy_j": 1.0 }} ],
  "eye": {{
    "position": [0, 0, 1], "direction": [0, 0, -1], "up": [0, 1, 0],
    "field_of_view": {{ "type": "cone", "half_angle_deg": 60 }},
    "response": "flat",
    "bins": {{ "start_m": 0.9, "width_m": 0.01, "count": 320 }}
  }}
}}"#
    )
}

fn parse(text: &str) -> Result<Scene, String> {
    tprf::scene::parse(&scene_file(), text).map_err(|e| e.to_string())
}

const SEPARATE: &str = r#"
    { "type": "quad", "corner": [-2, -2, 0], "edge_u": [4, 0, 0], "edge_v": [0, 4, 0], "material": "wood" },
    { "type": "quad", "corner": [-0.2, -0.2, 0.5], "edge_u": [0.4, 0, 0], "edge_v": [0, 0.4, 0], "material": "white" }"#;

fn obj_mesh(selection: &str) -> String {
    format!(
        r#"{{ "type": "mesh", "file": "meshes/table-and-plate.obj", "material": "black"{selection} }}"#
    )
}

const BY_NAME: &str = r#", "materials_by_name": { "table": "wood", "object": "white" }"#;

/// First-bounce energy (and its variance, an upper bound: bins of one path are anticorrelated)
/// in the plate's window [0.9, 1.5) m and the table's [1.9, 4.1) m.
fn windows(scene: &Scene) -> [(f64, f64); 2] {
    let t = common::render_with(scene, 20_000, 3, 1);
    let (layer, var) = (t.pixel_layer(1, 0), &t.layer_variances(1));
    let sum = |lo: f64, hi: f64| {
        let mut s = (0.0, 0.0);
        for i in 0..layer.len() {
            let at = t.axis.start_m + (i as f64 + 0.5) * t.axis.width_m;
            if at >= lo && at < hi {
                s.0 += layer[i];
                s.1 += var[i];
            }
        }
        s
    };
    [sum(0.9, 1.5), sum(1.9, 4.1)]
}

fn assert_agree(what: &str, a: (f64, f64), b: (f64, f64)) {
    let sigma = (a.1 + b.1).sqrt();
    assert!(a.0 > 0.0 && b.0 > 0.0, "{what}: no light ({a:?}, {b:?})");
    eprintln!(
        "{what}: {:.6e} vs {:.6e}, {:.2} sigma apart",
        a.0,
        b.0,
        (a.0 - b.0).abs() / sigma
    );
    assert!(
        (a.0 - b.0).abs() <= 5.0 * sigma,
        "{what}: {} vs {} differ by {:.1} sigma",
        a.0,
        b.0,
        (a.0 - b.0).abs() / sigma
    );
}

#[test]
fn obj_groups_mapped_to_materials_render_as_separate_shapes() {
    let separate = windows(&parse(&scene_text(SEPARATE)).unwrap());
    let mesh = windows(&parse(&scene_text(&obj_mesh(BY_NAME))).unwrap());
    assert_agree("plate", mesh[0], separate[0]);
    assert_agree("table", mesh[1], separate[1]);
    // The same mesh in one material: the table's window scales by the albedo ratio, so the
    // comparison above could tell a mapping that was ignored.
    let all_white = windows(&parse(&scene_text(&obj_mesh("").replace("black", "white"))).unwrap());
    let ratio = mesh[1].0 / all_white[1].0;
    eprintln!("table energy, mapped / all white: {ratio:.6}");
    assert!(
        (ratio - TABLE_ALBEDO / PLATE_ALBEDO).abs() < 0.05,
        "table energy ratio {ratio}"
    );
}

/// The same two parts as an ASCII STL (four triangles); a box around the plate makes it white,
/// the rest takes the default, wood.
#[test]
fn an_stl_box_selects_the_plate() {
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("parts.stl");
    let facet = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        let v = |p: [f64; 3]| format!("vertex {} {} {}\n", p[0], p[1], p[2]);
        format!(
            "facet normal 0 0 1\nouter loop\n{}{}{}endloop\nendfacet\n",
            v(a),
            v(b),
            v(c)
        )
    };
    let square = |h: f64, z: f64| {
        facet([-h, -h, z], [h, -h, z], [h, h, z]) + &facet([-h, -h, z], [h, h, z], [-h, h, z])
    };
    std::fs::write(
        &stl,
        format!(
            "solid parts\n{}{}endsolid parts\n",
            square(2.0, 0.0),
            square(0.2, 0.5)
        ),
    )
    .unwrap();
    let mesh = format!(
        r#"{{ "type": "mesh", "file": "{}", "material": "wood",
              "material_boxes": [ {{ "min": [-1, -1, 0.4], "max": [1, 1, 0.6], "material": "white" }} ] }}"#,
        stl.display()
    );
    let scene = parse(&scene_text(&mesh)).unwrap();
    let names: Vec<&str> = scene
        .primitives
        .iter()
        .map(|p| scene.material_names[p.material as usize].as_str())
        .collect();
    assert_eq!(names, ["wood", "wood", "white", "white"]);
    let separate = windows(&parse(&scene_text(SEPARATE)).unwrap());
    let boxed = windows(&scene);
    assert_agree("plate", boxed[0], separate[0]);
    assert_agree("table", boxed[1], separate[1]);
}

/// (what is wrong, the mesh entry, fragments of the error)
#[rustfmt::skip]
const REFUSED: &[(&str, &str, &[&str])] = &[
    ("a group the map lacks",
     r#"{ "type": "mesh", "file": "meshes/table-and-plate.obj", "material": "black", "materials_by_name": { "table": "wood" } }"#,
     &["at `shapes[0].materials_by_name`", "table-and-plate.obj` line 13", "`g object`", "does not map", "it maps: table"]),
    ("a mapped name no face has",
     r#"{ "type": "mesh", "file": "meshes/table-and-plate.obj", "material": "black", "materials_by_name": { "table": "wood", "object": "white", "vase": "white" } }"#,
     &["at `shapes[0].materials_by_name.vase`", "no face", "named `vase`", "table, object"]),
    ("an unknown material in the map",
     r#"{ "type": "mesh", "file": "meshes/table-and-plate.obj", "material": "black", "materials_by_name": { "table": "oak", "object": "white" } }"#,
     &["at `shapes[0].materials_by_name.table`", "unknown material `oak`"]),
    ("names and boxes at once",
     r#"{ "type": "mesh", "file": "meshes/table-and-plate.obj", "material": "black", "materials_by_name": { "table": "wood", "object": "white" }, "material_boxes": [ { "min": [0, 0, 0], "max": [1, 1, 1], "material": "white" } ] }"#,
     &["at `shapes[0]`", "not both"]),
    ("an inverted box",
     r#"{ "type": "mesh", "file": "meshes/table-and-plate.obj", "material": "black", "material_boxes": [ { "min": [0, 0, 1], "max": [1, 1, 0], "material": "white" } ] }"#,
     &["at `shapes[0].material_boxes[0]`", "not below its `max`"]),
];

#[test]
fn bad_material_selections_are_refused_with_file_and_line() {
    let failures: Vec<String> = REFUSED
        .iter()
        .filter_map(|(what, mesh, words)| {
            let err = match parse(&scene_text(mesh)) {
                Ok(_) => return Some(format!("{what}: accepted")),
                Err(e) => e,
            };
            let shown = scene_file().display().to_string();
            let missing: Vec<&&str> = words.iter().filter(|w| !err.contains(**w)).collect();
            (!err.starts_with(&shown) || !missing.is_empty())
                .then(|| format!("{what}: {err}\n  missing {missing:?}"))
        })
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn an_stl_cannot_be_mapped_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("t.stl");
    std::fs::write(&stl, "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n").unwrap();
    let mesh = format!(
        r#"{{ "type": "mesh", "file": "{}", "material": "wood", "materials_by_name": {{ "t": "white" }} }}"#,
        stl.display()
    );
    let err = parse(&scene_text(&mesh)).unwrap_err();
    assert!(
        err.contains("no named faces") && err.contains("material_boxes"),
        "{err}"
    );
}
