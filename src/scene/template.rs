//! A scene file used as a template: values replaced at JSON pointers (RFC 6901, e.g.
//! `/shapes/0/corner/2`) before the scene is validated, so one file serves every record of a
//! sweep (a plane moved to each measured distance, an eye placed at each recorded pose).
//!
//! [`Override`] is one fixed replacement; a [`RecordTemplate`] says how a record's parameters
//! (its pose, its named values such as `distance_m`) become overrides, so each record of a
//! capture gets its own scene.

use super::error::SceneError;
use std::collections::BTreeMap;
use std::path::Path;

/// One replacement: the value at `pointer` becomes `value`. The pointer must name a value that
/// exists in the template (an override that misses would silently simulate the wrong scene).
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    pub pointer: String,
    pub value: serde_json::Value,
}

/// The template's text with every override applied, in order. `file` names the template in
/// errors. The result is validated as any scene is (`scene::parse`), so a value of the wrong
/// type is refused there with the template's name.
pub fn apply_overrides(
    file: &Path,
    text: &str,
    overrides: &[Override],
) -> Result<String, SceneError> {
    if overrides.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: serde_json::Value =
        crate::json_file::parse(file, text).map_err(SceneError::Json)?;
    replace_at_pointers(&mut doc, overrides).map_err(|(pointer, problem)| {
        SceneError::Override {
            file: file.to_path_buf(),
            pointer,
            problem,
        }
    })?;
    Ok(pretty(&doc))
}

fn pretty(doc: &serde_json::Value) -> String {
    serde_json::to_string_pretty(doc).expect("a JSON value always serialises")
}

/// Replace each override's value in `doc`, in order; a pointer naming nothing is refused with
/// the pointer and why.
fn replace_at_pointers(
    doc: &mut serde_json::Value,
    overrides: &[Override],
) -> Result<(), (String, String)> {
    for o in overrides {
        let slot = doc.pointer_mut(&o.pointer).ok_or_else(|| {
            (
                o.pointer.clone(),
                "names no value in the template (a pointer must name an existing \
                 value, e.g. /shapes/0/corner/2)"
                    .to_string(),
            )
        })?;
        *slot = o.value.clone();
    }
    Ok(())
}

/// Parse the template with `overrides` applied into a validated scene.
pub fn parse_with_overrides(
    file: &Path,
    text: &str,
    overrides: &[Override],
) -> Result<super::Scene, SceneError> {
    let text = apply_overrides(file, text, overrides)?;
    super::parse(file, &text)
}

/// Where a record override's value comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum OverrideValue {
    /// A value given once for every record (any JSON value).
    Fixed(serde_json::Value),
    /// `scale * value + offset`, where `value` is the record's named value `name` (e.g. the
    /// plane's corner z = -1 x `distance_m`).
    FromRecord {
        name: String,
        scale: f64,
        offset: f64,
    },
}

/// One replacement whose value may depend on the record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordOverride {
    pub pointer: String,
    pub value: OverrideValue,
}

/// How a record's parameters give its scene from the template: the eye placed at the record's
/// pose (when `pose_from_record`), then the overrides applied in order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordTemplate {
    pub pose_from_record: bool,
    pub overrides: Vec<RecordOverride>,
    /// Lights (indices) put at the eye's position: an emitter that rides with the sensor.
    pub lights_at_eye: Vec<usize>,
}

/// The scene parameters one record was taken at, as a capture holds them. `label` names the
/// record in errors (e.g. `captures/tmf8820-plane-sweep record 12`).
#[derive(Debug, Clone, Copy)]
pub struct Record<'a> {
    pub label: &'a str,
    pub pose: Option<&'a [[f64; 4]; 4]>,
    pub values: &'a BTreeMap<String, f64>,
}

/// Put the eye of scene `doc` at `pose` (its placement fields replaced by the matrix) and each
/// light of `lights_at_eye` at the pose's origin.
fn place_eye(
    doc: &mut serde_json::Value,
    pose: &[[f64; 4]; 4],
    lights_at_eye: &[usize],
) -> Result<(), String> {
    let Some(eye) = doc.get_mut("eye").and_then(|e| e.as_object_mut()) else {
        return Err("the template has no `eye` object to place at the record's pose".into());
    };
    for f in PLACEMENT_FIELDS {
        eye.remove(f);
    }
    eye.insert("pose".into(), serde_json::json!(pose));
    let origin = [pose[0][3], pose[1][3], pose[2][3]];
    for &i in lights_at_eye {
        let Some(light) = doc
            .pointer_mut(&format!("/lights/{i}"))
            .and_then(|l| l.as_object_mut())
        else {
            return Err(format!("the template has no light {i} to put at the eye"));
        };
        light.insert("position".into(), serde_json::json!(origin));
    }
    Ok(())
}

/// A record's scene text (as [`RecordTemplate::scene_text`] made it) with its eye moved to
/// `pose` (and the lights that ride with it) and numbers set at pointers: the same record under
/// other values of the geometry a sweep fits. Errors say which pointer or light.
pub fn regeometry(
    file: &Path,
    text: &str,
    pose: Option<&[[f64; 4]; 4]>,
    lights_at_eye: &[usize],
    numbers: &[(String, f64)],
) -> Result<String, SceneError> {
    let fail = |problem: String| SceneError::Record {
        file: file.to_path_buf(),
        record: "(geometry fit)".into(),
        problem,
    };
    let mut doc: serde_json::Value =
        crate::json_file::parse(file, text).map_err(SceneError::Json)?;
    if let Some(pose) = pose {
        place_eye(&mut doc, pose, lights_at_eye).map_err(fail)?;
    }
    let overrides = numbers
        .iter()
        .map(|(pointer, v)| {
            serde_json::Number::from_f64(*v)
                .map(|n| Override {
                    pointer: pointer.clone(),
                    value: serde_json::Value::Number(n),
                })
                .ok_or_else(|| fail(format!("{pointer}: {v} is not a finite number")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    replace_at_pointers(&mut doc, &overrides)
        .map_err(|(pointer, problem)| fail(format!("override {pointer}: {problem}")))?;
    Ok(pretty(&doc))
}

/// The eye fields a pose replaces; an override of one of them would be thrown away.
const PLACEMENT_FIELDS: [&str; 5] = ["position", "look_at", "direction", "up", "pose"];

/// Whether `pointer` names the eye's placement (which a record's pose replaces).
pub fn names_eye_placement(pointer: &str) -> bool {
    PLACEMENT_FIELDS.iter().any(|f| {
        let at = format!("/eye/{f}");
        pointer == at || pointer.starts_with(&format!("{at}/"))
    })
}

impl RecordOverride {
    /// The fixed replacement this override makes for `record`.
    fn resolve(&self, record: &Record) -> Result<Override, String> {
        let value = match &self.value {
            OverrideValue::Fixed(v) => v.clone(),
            OverrideValue::FromRecord {
                name,
                scale,
                offset,
            } => {
                let Some(&x) = record.values.get(name) else {
                    let has: Vec<&str> = record.values.keys().map(String::as_str).collect();
                    let has = if has.is_empty() {
                        "none".to_string()
                    } else {
                        has.join(", ")
                    };
                    return Err(format!(
                        "override {}: the record has no value `{name}` (it has: {has})",
                        self.pointer
                    ));
                };
                let y = scale * x + offset;
                serde_json::Number::from_f64(y)
                    .map(serde_json::Value::Number)
                    .ok_or_else(|| {
                        format!(
                            "override {}: {scale} x `{name}` ({x}) + {offset} is not a finite number",
                            self.pointer
                        )
                    })?
            }
        };
        Ok(Override {
            pointer: self.pointer.clone(),
            value,
        })
    }
}

impl RecordTemplate {
    /// The template's text as `record`'s scene: the record's pose in place of the eye's
    /// placement (position, look_at, direction, up), then every override. Errors name the
    /// template, the record and the pointer.
    pub fn scene_text(
        &self,
        file: &Path,
        text: &str,
        record: &Record,
    ) -> Result<String, SceneError> {
        let fail = |problem: String| SceneError::Record {
            file: file.to_path_buf(),
            record: record.label.to_string(),
            problem,
        };
        let mut doc: serde_json::Value =
            crate::json_file::parse(file, text).map_err(SceneError::Json)?;
        let overrides = self
            .overrides
            .iter()
            .map(|o| {
                if self.pose_from_record && names_eye_placement(&o.pointer) {
                    return Err(format!("override {}: the eye is placed by the record's pose, which replaces this value", o.pointer));
                }
                o.resolve(record)
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(fail)?;
        if self.pose_from_record {
            let pose = record.pose.ok_or_else(|| {
                fail(
                    "the record has no pose, but its scene takes the eye's pose from the record"
                        .into(),
                )
            })?;
            crate::geometry::rigid_pose(pose)
                .map_err(|e| fail(format!("the record's pose: {e}")))?;
            place_eye(&mut doc, pose, &self.lights_at_eye).map_err(fail)?;
        }
        replace_at_pointers(&mut doc, &overrides)
            .map_err(|(pointer, problem)| fail(format!("override {pointer}: {problem}")))?;
        Ok(pretty(&doc))
    }

    /// `record`'s scene, validated. An error in the resulting scene is reported with the
    /// record's name; its line numbers are those of the template as rewritten.
    pub fn scene(
        &self,
        file: &Path,
        text: &str,
        record: &Record,
    ) -> Result<super::Scene, SceneError> {
        let text = self.scene_text(file, text, record)?;
        super::parse(file, &text).map_err(|e| SceneError::Record {
            file: file.to_path_buf(),
            record: record.label.to_string(),
            problem: format!(
                "with this record's pose and overrides the template is not a valid scene (lines as rewritten): {e}"
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLANE: &str = include_str!("../../scenes/tmf8820-plane.json");

    #[test]
    fn an_override_moves_the_eye_and_light() {
        let file = Path::new("scenes/tmf8820-plane.json");
        let o = |p: &str, v: f64| Override {
            pointer: p.into(),
            value: serde_json::json!(v),
        };
        let scene = parse_with_overrides(
            file,
            PLANE,
            &[o("/eye/position/2", 0.3), o("/lights/0/position/2", 0.3)],
        )
        .unwrap();
        assert_eq!(scene.eye.position.z, 0.3);
    }

    #[test]
    fn a_pointer_that_misses_is_refused_by_name() {
        let file = Path::new("scenes/tmf8820-plane.json");
        let err = apply_overrides(
            file,
            PLANE,
            &[Override {
                pointer: "/eye/positon/2".into(),
                value: serde_json::json!(0.3),
            }],
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("/eye/positon/2") && err.contains("tmf8820-plane.json"),
            "{err}"
        );
    }

    fn from_distance(pointer: &str, scale: f64, offset: f64) -> RecordOverride {
        RecordOverride {
            pointer: pointer.into(),
            value: OverrideValue::FromRecord {
                name: "distance_m".into(),
                scale,
                offset,
            },
        }
    }

    fn values(distance_m: f64) -> BTreeMap<String, f64> {
        BTreeMap::from([("distance_m".to_string(), distance_m)])
    }

    /// The TMF8820 plane's sensor looking straight down from 0.3 m, its x column along world -y
    /// (as the robot rig of the plane sweep reports it).
    const DOWN: [[f64; 4]; 4] = [
        [0.0, -1.0, 0.0, 0.1],
        [-1.0, 0.0, 0.0, -0.6],
        [0.0, 0.0, -1.0, 0.3],
        [0.0, 0.0, 0.0, 1.0],
    ];

    #[test]
    fn a_record_value_moves_the_plane_through_an_affine_map() {
        let file = Path::new("scenes/tmf8820-plane.json");
        let t = RecordTemplate {
            lights_at_eye: vec![],
            pose_from_record: false,
            overrides: vec![from_distance("/shapes/0/corner/2", -1.0, 0.05)],
        };
        let v = values(0.25);
        let record = Record {
            label: "record 7",
            pose: None,
            values: &v,
        };
        let scene = t.scene(file, PLANE, &record).unwrap();
        let crate::geometry::Shape::Parallelogram { corner, .. } = scene.primitives[0].shape else {
            panic!("the plane is a parallelogram");
        };
        assert!((corner.z - (-0.25 + 0.05)).abs() < 1e-15, "{corner}");
        assert_eq!(corner.x, -1.0);
    }

    #[test]
    fn a_light_at_the_eye_rides_with_the_pose_and_regeometry_moves_both() {
        let file = Path::new("scenes/tmf8820-plane.json");
        let t = RecordTemplate {
            pose_from_record: true,
            overrides: vec![],
            lights_at_eye: vec![0],
        };
        let v = BTreeMap::new();
        let record = Record {
            label: "record 0",
            pose: Some(&DOWN),
            values: &v,
        };
        let text = t.scene_text(file, PLANE, &record).unwrap();
        let scene = crate::scene::parse(file, &text).unwrap();
        use crate::geometry::Vec3;
        let crate::scene::Light::Point { position, .. } = scene.lights[0] else {
            panic!("the template's light is a point")
        };
        assert_eq!(position, Vec3::new(0.1, -0.6, 0.3));
        let mut moved = DOWN;
        moved[2][3] = 0.35;
        let again = regeometry(
            file,
            &text,
            Some(&moved),
            &[0],
            &[("/shapes/0/corner/2".into(), -0.01)],
        )
        .unwrap();
        let scene = crate::scene::parse(file, &again).unwrap();
        let crate::scene::Light::Point { position, .. } = scene.lights[0] else {
            panic!("the template's light is a point")
        };
        assert_eq!(position, Vec3::new(0.1, -0.6, 0.35));
        assert_eq!(scene.eye.position, Vec3::new(0.1, -0.6, 0.35));
        let crate::geometry::Shape::Parallelogram { corner, .. } = scene.primitives[0].shape else {
            panic!("the plane is a parallelogram");
        };
        assert_eq!(corner.z, -0.01);
        let err = regeometry(
            file,
            &text,
            None,
            &[],
            &[("/shapes/9/corner/2".into(), 0.0)],
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("/shapes/9/corner/2"), "{err}");
    }

    #[test]
    fn a_record_pose_replaces_the_eye_placement() {
        let file = Path::new("scenes/tmf8820-plane.json");
        let t = RecordTemplate {
            lights_at_eye: vec![],
            pose_from_record: true,
            overrides: vec![],
        };
        let v = BTreeMap::new();
        let record = Record {
            label: "record 0",
            pose: Some(&DOWN),
            values: &v,
        };
        let eye = t.scene(file, PLANE, &record).unwrap().eye;
        use crate::geometry::Vec3;
        assert_eq!(eye.position, Vec3::new(0.1, -0.6, 0.3));
        assert_eq!(eye.forward, Vec3::new(0.0, 0.0, -1.0));
        assert_eq!(eye.right, Vec3::new(0.0, -1.0, 0.0));
        assert_eq!(eye.up, Vec3::new(-1.0, 0.0, 0.0));
    }

    #[test]
    fn record_errors_name_template_record_and_pointer() {
        let file = Path::new("scenes/tmf8820-plane.json");
        let none = BTreeMap::new();
        let bare = Record {
            label: "captures/x record 3",
            pose: None,
            values: &none,
        };
        let moved = RecordTemplate {
            lights_at_eye: vec![],
            pose_from_record: false,
            overrides: vec![from_distance("/shapes/0/corner/2", -1.0, 0.0)],
        };
        let err = moved.scene(file, PLANE, &bare).unwrap_err().to_string();
        for part in [
            "tmf8820-plane.json",
            "captures/x record 3",
            "/shapes/0/corner/2",
            "no value `distance_m`",
        ] {
            assert!(err.contains(part), "{part} missing from: {err}");
        }

        let posed = RecordTemplate {
            lights_at_eye: vec![],
            pose_from_record: true,
            overrides: vec![],
        };
        let err = posed.scene(file, PLANE, &bare).unwrap_err().to_string();
        assert!(err.contains("record 3") && err.contains("no pose"), "{err}");

        let mut scaled = DOWN;
        scaled[2][2] = -2.0;
        let with_bad_pose = Record {
            pose: Some(&scaled),
            ..bare
        };
        let err = posed
            .scene(file, PLANE, &with_bad_pose)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("record 3") && err.contains("z column has length 2"),
            "{err}"
        );

        let both = RecordTemplate {
            lights_at_eye: vec![],
            pose_from_record: true,
            overrides: vec![from_distance("/eye/position/2", 1.0, 0.0)],
        };
        let v = values(0.2);
        let full = Record {
            label: "record 4",
            pose: Some(&DOWN),
            values: &v,
        };
        let err = both.scene(file, PLANE, &full).unwrap_err().to_string();
        assert!(
            err.contains("/eye/position/2") && err.contains("record's pose"),
            "{err}"
        );

        let missing = RecordTemplate {
            lights_at_eye: vec![],
            pose_from_record: false,
            overrides: vec![from_distance("/shapes/1/corner/2", 1.0, 0.0)],
        };
        let err = missing.scene(file, PLANE, &full).unwrap_err().to_string();
        assert!(
            err.contains("record 4")
                && err.contains("/shapes/1/corner/2")
                && err.contains("names no value"),
            "{err}"
        );
    }
}
