//! The scene file format as serde types: what a user writes, before names and units are resolved.
//!
//! Every struct refuses unknown fields, so a misspelt key is an error rather than a silent default.

use super::values::{Count, OpenAngleDeg, Positive, UnitInterval};
use serde::Deserialize;
use std::collections::BTreeMap;

pub type Vec3File = [f64; 3];
/// A 4x4 matrix, row-major.
pub type PoseFile = [[f64; 4]; 4];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// One line saying what the scene is for.
    #[serde(default)]
    pub description: String,
    #[serde(deserialize_with = "unique_names")]
    pub materials: BTreeMap<String, MaterialFile>,
    pub shapes: Vec<ShapeFile>,
    #[serde(default)]
    pub lights: Vec<LightFile>,
    pub eye: EyeFile,
    #[serde(default)]
    pub render: RenderFile,
    /// The seed's convex regions: each lists the shapes (indices into `shapes`) that bound it;
    /// regions meet at shapes of material `virtual` (portals). Used by the cells method for
    /// visibility without shadow rays.
    #[serde(default)]
    pub regions: Vec<RegionFile>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionFile {
    pub name: String,
    pub shapes: Vec<usize>,
}

/// A name-to-value map that refuses a name given twice (a plain map would keep the last silently).
fn unique_names<'de, D, T>(de: D) -> Result<BTreeMap<String, T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    unique_keys(de, "each material needs its own name")
}

/// As [`unique_names`], for the names of a mesh's faces.
fn unique_mesh_names<'de, D>(de: D) -> Result<BTreeMap<String, String>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    unique_keys(de, "each name of the mesh maps to one material")
}

fn unique_keys<'de, D, T>(de: D, rule: &'static str) -> Result<BTreeMap<String, T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    struct Names<T>(std::marker::PhantomData<T>, &'static str);
    impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for Names<T> {
        type Value = BTreeMap<String, T>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an object of named entries")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut map: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some(name) = map.next_key::<String>()? {
                if out.contains_key(&name) {
                    return Err(serde::de::Error::custom(format!(
                        "duplicate name `{name}`: {}",
                        self.1
                    )));
                }
                let value = map.next_value()?;
                out.insert(name, value);
            }
            Ok(out)
        }
    }
    de.deserialize_map(Names(std::marker::PhantomData, rule))
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum MaterialFile {
    Lambertian {
        albedo: UnitInterval,
    },
    Mirror {
        reflectance: UnitInterval,
    },
    Absorber {},
    /// The seed's virtual interface: light passes unchanged (K = delta).
    Virtual {},
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeFile {
    /// Parallelogram `corner + a edge_u + b edge_v`, a, b in [0, 1].
    Quad {
        corner: Vec3File,
        edge_u: Vec3File,
        edge_v: Vec3File,
        material: String,
        #[serde(default)]
        transform: Vec<TransformStepFile>,
    },
    /// Mitsuba's rectangle: [-1, 1]^2 in the plane z = 0, normal +z, then `transform`.
    Rectangle {
        material: String,
        #[serde(default)]
        transform: Vec<TransformStepFile>,
    },
    /// Mitsuba's cube: [-1, 1]^3, then `transform`.
    Cube {
        material: String,
        #[serde(default)]
        transform: Vec<TransformStepFile>,
    },
    Triangle {
        vertices: [Vec3File; 3],
        material: String,
        #[serde(default)]
        transform: Vec<TransformStepFile>,
    },
    /// A triangle mesh from an OBJ or STL (ASCII or binary) file, relative to the scene file.
    /// `material` is the default; give `materials_by_name` (OBJ) or `material_boxes` for more.
    Mesh {
        file: String,
        material: String,
        /// OBJ only: a face's name (the `usemtl` material in effect, else its `g` or `o` group)
        /// to a scene material; faces without a name take `material`.
        #[serde(default, deserialize_with = "unique_mesh_names")]
        materials_by_name: BTreeMap<String, String>,
        /// Boxes in the mesh file's own coordinates: a triangle takes the material of the first
        /// box that holds its centroid, else `material`.
        #[serde(default)]
        material_boxes: Vec<MaterialBoxFile>,
        #[serde(default)]
        transform: Vec<TransformStepFile>,
    },
    Sphere {
        center: Vec3File,
        radius: Positive,
        material: String,
        #[serde(default)]
        transform: Vec<TransformStepFile>,
    },
}

/// An axis-aligned box `[min, max]` (bounds included) and the material of the mesh triangles
/// whose centroid it holds.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialBoxFile {
    pub min: Vec3File,
    pub max: Vec3File,
    pub material: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TransformStepFile {
    Translate(Vec3File),
    Rotate {
        axis: Vec3File,
        angle_deg: f64,
    },
    Scale(ScaleFile),
    LookAt {
        origin: Vec3File,
        target: Vec3File,
        up: Vec3File,
    },
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged)]
pub enum ScaleFile {
    Uniform(f64),
    PerAxis(Vec3File),
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum LightFile {
    /// Isotropic point light: give the pulse energy or the radiant intensity, not both.
    Point {
        position: Vec3File,
        energy_j: Option<Positive>,
        intensity_j_per_sr: Option<Positive>,
        #[serde(default)]
        emission: EmissionFile,
    },
    /// A narrow beam: energy spread uniformly over a cone of half-angle `divergence_deg`.
    Laser {
        position: Vec3File,
        direction: Vec3File,
        divergence_deg: Positive,
        energy_j: Positive,
        #[serde(default)]
        emission: EmissionFile,
    },
    /// A one-sided Lambertian emitter on a quad or rectangle (a diffused LED): give the radiance
    /// (time-integrated, J m^-2 sr^-1) or the pulse energy, not both.
    Area {
        shape: ShapeFile,
        radiance: Option<Positive>,
        energy_j: Option<Positive>,
        #[serde(default)]
        emission: EmissionFile,
    },
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum EmissionFile {
    Impulse {
        #[serde(default)]
        delay_s: f64,
    },
    Rect {
        #[serde(default)]
        start_s: f64,
        width_s: Positive,
    },
    Gaussian {
        #[serde(default)]
        center_s: f64,
        fwhm_s: Positive,
    },
}

impl Default for EmissionFile {
    fn default() -> Self {
        EmissionFile::Impulse { delay_s: 0.0 }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EyeFile {
    /// Placed by `position`, one of `look_at` (a point) and `direction`, and `up`; or by `pose`.
    pub position: Option<Vec3File>,
    pub look_at: Option<Vec3File>,
    pub direction: Option<Vec3File>,
    pub up: Option<Vec3File>,
    /// Sensor-to-world 4x4 matrix, row-major (`pose[row][col]`), as robot arms report it: the eye
    /// looks along its z column, zone and pixel x along its x column, y along its y column, and
    /// sits at its translation (column 3).
    pub pose: Option<PoseFile>,
    pub field_of_view: FieldOfViewFile,
    pub response: ResponseFile,
    pub bins: BinsFile,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum FieldOfViewFile {
    /// Everything within `half_angle_deg` of the look direction (up to 180: the whole sphere).
    Cone { half_angle_deg: f64 },
    /// One rectangular field of view, full angles.
    Frustum {
        width_deg: OpenAngleDeg,
        height_deg: OpenAngleDeg,
    },
    /// A rows x columns grid of equal zones over a frustum, row 0 at the top.
    ZoneGrid {
        rows: Count,
        columns: Count,
        width_deg: OpenAngleDeg,
        height_deg: OpenAngleDeg,
    },
    /// Zones given one by one as angular rectangles (x to the right, y up, degrees from the look
    /// direction), laid out `columns` per row.
    Zones {
        columns: Count,
        zones: Vec<ZoneFile>,
    },
    /// A pinhole image, `fov_deg` across the axis `fov_axis` names.
    Image {
        width: Count,
        height: Count,
        fov_deg: OpenAngleDeg,
        #[serde(default)]
        fov_axis: FovAxisFile,
    },
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneFile {
    pub x_deg: [f64; 2],
    pub y_deg: [f64; 2],
}

#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FovAxisFile {
    X,
    Y,
    #[default]
    Smaller,
    Larger,
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ResponseFile {
    Flat,
    Isotropic,
    Radiance,
}

/// Time bins: a start and a width each in seconds (`_s`) or optical path length (`_m`), and a count.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinsFile {
    pub start_s: Option<f64>,
    pub start_m: Option<f64>,
    pub width_s: Option<Positive>,
    pub width_m: Option<Positive>,
    pub count: Count,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderFile {
    /// Samples per pixel when the command line does not say.
    pub samples: Option<u64>,
    /// Bounce layers reported separately when the command line does not say.
    pub max_bounces: Option<usize>,
    pub seed: Option<u64>,
}
