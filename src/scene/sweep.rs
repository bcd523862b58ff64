//! Sweep files: a scene template paired with the records of captures (bundle folders) and the
//! overrides that give each record its scene, parsed into a [`SweepPlan`] with located errors.
//!
//! Two forms. One capture, a selection of its records and overrides for all of them:
//! `{"template": "../x.json", "capture": "../../captures/NAME", "records": "all" | [0, 3] |
//! {"value": "distance_m", "min": 0.1, "max": 0.4}, "parameter": "distance_m", "overrides":
//! [{"pointer": "/eye/position/2", "from": "distance_m", "scale": 1, "offset": 0}],
//! "pose": "from-record" | null, "scored_apart": (a selection as `records`)}`; or a list of entries, each a capture with an optional record
//! index, its own overrides and named values: `{"template": .., "entries": [{"capture": ..,
//! "record": 2, "values": {"distance_m": 0.2}, "overrides": [..]}]}` (the top-level `overrides`
//! and `pose` apply to every entry, before its own). Paths are relative to the sweep file. No
//! capture is read here: the comparison resolves the records with [`RecordSelection::select`].

use super::error::SceneError;
use super::template::{OverrideValue, RecordOverride, RecordTemplate, names_eye_placement};
use crate::json_file::{self, JsonError, JsonKind, JsonPath, LoadError};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A validated sweep: the template and, per capture, which records and how each gets its scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPlan {
    /// The sweep file itself, for messages.
    pub file: PathBuf,
    pub description: String,
    /// The scene template, relative to the working directory (resolved from the sweep file).
    pub template: PathBuf,
    /// The record value the sweep runs over (tables and plots put it on their x axis).
    pub parameter: Option<String>,
    pub groups: Vec<SweepGroup>,
    /// Geometry fitted once across the sweep (the sensor's mounting, scene lengths), if asked.
    pub geometry: Option<GeometryFit>,
}

/// What of the geometry a sweep fits once across its records: the sensor's mounting on the
/// arm (a small rigid correction applied after each record's pose: eye = pose x mounting) and
/// lengths of the scene named by pointers (e.g. the height of the table the poses are measured
/// above, which a robot's frame does not record).
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryFit {
    pub mounting: bool,
    pub scene: Vec<SceneLength>,
}

/// A length in the template (metres) fitted across the sweep, starting at the template's value.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneLength {
    pub pointer: String,
    pub name: String,
    /// Where the fit starts (metres), when not at the template's value.
    pub start_m: Option<f64>,
}

/// Records of one capture bundle that share how their scene is made.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepGroup {
    /// The capture bundle's folder (resolved from the sweep file).
    pub capture: PathBuf,
    pub records: RecordSelection,
    /// Records scored under the unit fitted on `records` but not fitted themselves (e.g. the
    /// near, piled-up records of a distance sweep), reported apart.
    pub scored_apart: Option<RecordSelection>,
    pub scene: RecordTemplate,
    /// Named values the sweep file gives these records, beside those the records carry.
    pub values: BTreeMap<String, f64>,
}

/// Which records of a capture a group takes.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordSelection {
    All,
    /// These record indices, in this order.
    Indices(Vec<u32>),
    /// The records whose named value lies in [min, max] (either bound may be absent).
    ValueRange {
        value: String,
        min: Option<f64>,
        max: Option<f64>,
    },
}

impl RecordSelection {
    /// Positions in `records` (each a record's index and its named values, in the capture's
    /// order) of the selected records. An index the capture lacks, a record without the value a
    /// range filters on, or a selection that leaves nothing is an error saying so.
    pub fn select(&self, records: &[(u32, &BTreeMap<String, f64>)]) -> Result<Vec<usize>, String> {
        let chosen: Vec<usize> = match self {
            RecordSelection::All => (0..records.len()).collect(),
            RecordSelection::Indices(wanted) => wanted
                .iter()
                .map(|&w| {
                    records.iter().position(|(i, _)| *i == w).ok_or_else(|| {
                        format!("the sweep selects record {w}, which the capture does not have")
                    })
                })
                .collect::<Result<_, _>>()?,
            RecordSelection::ValueRange { value, min, max } => {
                let mut chosen = Vec::new();
                for (k, (index, values)) in records.iter().enumerate() {
                    let Some(&x) = values.get(value) else {
                        return Err(format!(
                            "record {index} has no value `{value}`, which the sweep selects records by"
                        ));
                    };
                    if min.is_none_or(|m| x >= m) && max.is_none_or(|m| x <= m) {
                        chosen.push(k);
                    }
                }
                chosen
            }
        };
        if chosen.is_empty() {
            return Err("the sweep's selection leaves no records of the capture".into());
        }
        Ok(chosen)
    }
}

impl SweepGroup {
    /// A record's named values with the ones the sweep gives it; a name given by both is an
    /// error (one of the two would be silently ignored).
    pub fn record_values(
        &self,
        own: &BTreeMap<String, f64>,
    ) -> Result<BTreeMap<String, f64>, String> {
        let mut all = own.clone();
        for (name, &v) in &self.values {
            if let Some(&mine) = own.get(name) {
                return Err(format!(
                    "the record carries `{name}` = {mine} and the sweep file gives it {v}: keep one"
                ));
            }
            all.insert(name.clone(), v);
        }
        Ok(all)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error(transparent)]
    Json(#[from] JsonError),
    /// The template named by the sweep cannot be read, or an override's pointer names nothing in
    /// it.
    #[error("{sweep}: template: {source}")]
    Template {
        sweep: PathBuf,
        source: Box<SceneError>,
    },
}

const SWEEP_FILE: JsonKind = JsonKind {
    what: "sweep file",
    max_bytes: 64 << 20,
};

/// Read and validate a sweep file, and check that the template it names is a scene file's JSON
/// in which every override's pointer names a value. Captures are not read.
pub fn load(file: &Path) -> Result<SweepPlan, SweepError> {
    let text = json_file::read_text(file, &SWEEP_FILE)?;
    plan(file, &text, true)
}

/// Validate sweep text without reading anything else; `file` names it in errors and anchors
/// its relative paths.
pub fn parse(file: &Path, text: &str) -> Result<SweepPlan, SweepError> {
    plan(file, text, false)
}

/// The template's JSON, for checking pointers against it.
fn template_doc(sweep: &Path, template: &Path) -> Result<serde_json::Value, SweepError> {
    let fail = |e: SceneError| SweepError::Template {
        sweep: sweep.to_path_buf(),
        source: Box::new(e),
    };
    let text = json_file::read_text(template, &super::SCENE_FILE).map_err(|e| fail(e.into()))?;
    json_file::parse(template, &text).map_err(|e| fail(e.into()))
}

/// What the overrides are checked against while they are read.
struct OverrideRules<'a> {
    pose_from_record: bool,
    /// The template (when it was read) and its path, to refuse a pointer that names nothing.
    template: Option<(&'a Path, &'a serde_json::Value)>,
}

fn plan(file: &Path, text: &str, read_template: bool) -> Result<SweepPlan, SweepError> {
    let raw: SweepFileJson = json_file::parse(file, text)?;
    let at = |path: &JsonPath, message: String| {
        SweepError::Json(JsonError::at(file, text, path, message))
    };
    let root = JsonPath::root();
    let base = file.parent().unwrap_or(Path::new(""));
    let template = base.join(&raw.template);
    let pose_from_record = match raw.pose.as_deref() {
        None => false,
        Some("from-record") => true,
        Some(other) => {
            return Err(at(
                &root.key("pose"),
                format!("expected \"from-record\" or null, got \"{other}\""),
            ));
        }
    };
    let doc = if read_template {
        Some(template_doc(file, &template)?)
    } else {
        None
    };
    let rules = OverrideRules {
        pose_from_record,
        template: doc.as_ref().map(|d| (template.as_path(), d)),
    };
    let shared = overrides(&raw.overrides, &root.key("overrides"), &rules, &at)?;
    let lights_at_eye = lights_at_eye(&raw.lights_at_eye, doc.as_ref(), &root, &at)?;
    let geometry = raw
        .fit_geometry
        .as_ref()
        .map(|g| geometry_fit(g, pose_from_record, &rules, &shared, &root, &at))
        .transpose()?;
    let groups = match (raw.capture, raw.records, raw.entries) {
        (Some(capture), records, None) => {
            let records = match records {
                None => RecordSelection::All,
                Some(r) => selection(&r, &root.key("records"), &at)?,
            };
            let scored_apart = raw
                .scored_apart
                .as_ref()
                .map(|v| selection(v, &root.key("scored_apart"), &at))
                .transpose()?;
            vec![SweepGroup {
                capture: base.join(capture),
                records,
                scored_apart,
                scene: RecordTemplate {
                    pose_from_record,
                    overrides: shared,
                    lights_at_eye: lights_at_eye.clone(),
                },
                values: BTreeMap::new(),
            }]
        }
        (None, None, Some(entries)) => {
            if raw.scored_apart.is_some() {
                return Err(at(
                    &root.key("scored_apart"),
                    "`scored_apart` selects records of `capture`; a list of entries has none"
                        .into(),
                ));
            }
            if entries.is_empty() {
                return Err(at(
                    &root.key("entries"),
                    "the sweep lists no entries".into(),
                ));
            }
            let mut groups = Vec::with_capacity(entries.len());
            for (k, e) in entries.into_iter().enumerate() {
                let path = root.key("entries").index(k);
                let mut all = shared.clone();
                all.extend(overrides(
                    &e.overrides,
                    &path.key("overrides"),
                    &rules,
                    &at,
                )?);
                for (name, v) in &e.values {
                    if !v.is_finite() {
                        return Err(at(
                            &path.key("values").key(name),
                            format!("expected a finite number, got {v}"),
                        ));
                    }
                }
                groups.push(SweepGroup {
                    capture: base.join(e.capture),
                    records: e
                        .record
                        .map_or(RecordSelection::All, |i| RecordSelection::Indices(vec![i])),
                    scored_apart: None,
                    scene: RecordTemplate {
                        pose_from_record,
                        overrides: all,
                        lights_at_eye: lights_at_eye.clone(),
                    },
                    values: e.values,
                });
            }
            groups
        }
        (Some(_), _, Some(_)) => {
            return Err(at(
                &root.key("entries"),
                "give `capture` (with `records`) or a list of `entries`, not both".into(),
            ));
        }
        (None, Some(_), _) => {
            return Err(at(
                &root.key("records"),
                "`records` selects records of `capture`: give the capture too (or list `entries`)"
                    .into(),
            ));
        }
        (None, None, None) => {
            return Err(at(&root, "say which records the sweep takes: `capture` (with `records`) or a list of `entries`".into()));
        }
    };
    Ok(SweepPlan {
        file: file.to_path_buf(),
        description: raw.description,
        template,
        parameter: raw.parameter,
        groups,
        geometry,
    })
}

/// The lights placed at the eye, checked against the template's lights when it was read.
fn lights_at_eye(
    list: &[usize],
    doc: Option<&serde_json::Value>,
    root: &JsonPath,
    at: &At,
) -> Result<Vec<usize>, SweepError> {
    for (k, &i) in list.iter().enumerate() {
        let path = root.key("lights_at_eye").index(k);
        if list[..k].contains(&i) {
            return Err(at(&path, format!("light {i} is listed twice")));
        }
        if let Some(doc) = doc {
            let light = doc.pointer(&format!("/lights/{i}"));
            let Some(light) = light else {
                let count = doc
                    .get("lights")
                    .and_then(|l| l.as_array())
                    .map_or(0, Vec::len);
                return Err(at(
                    &path,
                    format!("the template has {count} lights, so there is no light {i}"),
                ));
            };
            if light.get("position").is_none() {
                return Err(at(
                    &path,
                    format!(
                        "light {i} of the template has no `position` to put at the eye (area lights cannot ride with the sensor)"
                    ),
                ));
            }
        }
    }
    Ok(list.to_vec())
}

/// `fit_geometry` checked: the mounting needs the records' poses; each scene length must name a
/// number in the template that no override already sets.
fn geometry_fit(
    raw: &FitGeometryJson,
    pose_from_record: bool,
    rules: &OverrideRules,
    shared: &[RecordOverride],
    root: &JsonPath,
    at: &At,
) -> Result<GeometryFit, SweepError> {
    let path = root.key("fit_geometry");
    if raw.mounting && !pose_from_record {
        return Err(at(
            &path.key("mounting"),
            "the mounting is a correction to each record's pose: set `\"pose\": \"from-record\"` too".into(),
        ));
    }
    if !raw.mounting && raw.scene.is_empty() {
        return Err(at(
            &path,
            "nothing to fit: set `mounting` to true or list `scene` lengths".into(),
        ));
    }
    let mut scene = Vec::with_capacity(raw.scene.len());
    for (k, length) in raw.scene.iter().enumerate() {
        let here = path.key("scene").index(k).key("pointer");
        if !length.pointer.starts_with('/') || names_eye_placement(&length.pointer) {
            return Err(at(
                &here,
                format!(
                    "expected a JSON pointer to a length of the scene (not the eye's placement), got \"{}\"",
                    length.pointer
                ),
            ));
        }
        if shared.iter().any(|o| o.pointer == length.pointer) {
            return Err(at(
                &here,
                format!(
                    "{} is also set by an override: fit it or set it, not both",
                    length.pointer
                ),
            ));
        }
        if let Some((template, doc)) = rules.template
            && !doc
                .pointer(&length.pointer)
                .is_some_and(|v| v.is_f64() || v.is_i64() || v.is_u64())
        {
            return Err(at(
                &here,
                format!(
                    "{} names no number in the template {}",
                    length.pointer,
                    template.display()
                ),
            ));
        }
        if let Some(v) = length.start_m
            && !v.is_finite()
        {
            return Err(at(
                &path.key("scene").index(k).key("start_m"),
                format!("expected a finite number of metres, got {v}"),
            ));
        }
        scene.push(SceneLength {
            pointer: length.pointer.clone(),
            name: length
                .name
                .clone()
                .unwrap_or_else(|| length.pointer.clone()),
            start_m: length.start_m,
        });
    }
    Ok(GeometryFit {
        mounting: raw.mounting,
        scene,
    })
}

/// The sweep file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFileJson {
    #[serde(default)]
    description: String,
    template: String,
    #[serde(default)]
    parameter: Option<String>,
    #[serde(default)]
    pose: Option<String>,
    #[serde(default)]
    overrides: Vec<OverrideJson>,
    #[serde(default)]
    capture: Option<String>,
    /// Read as JSON and checked by hand: `"all"`, a list of indices or a value range.
    #[serde(default)]
    records: Option<serde_json::Value>,
    /// The same forms as `records`: records scored under the unit fitted on `records`.
    #[serde(default)]
    scored_apart: Option<serde_json::Value>,
    #[serde(default)]
    entries: Option<Vec<EntryJson>>,
    /// Point or laser lights (indices in the template) placed at each record's eye position: the
    /// emitter rides with the sensor.
    #[serde(default)]
    lights_at_eye: Vec<usize>,
    #[serde(default)]
    fit_geometry: Option<FitGeometryJson>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FitGeometryJson {
    #[serde(default)]
    mounting: bool,
    #[serde(default)]
    scene: Vec<SceneLengthJson>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneLengthJson {
    pointer: String,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    start_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EntryJson {
    capture: String,
    #[serde(default)]
    record: Option<u32>,
    #[serde(default)]
    values: BTreeMap<String, f64>,
    #[serde(default)]
    overrides: Vec<OverrideJson>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OverrideJson {
    pointer: String,
    #[serde(default)]
    value: Option<serde_json::Value>,
    #[serde(default)]
    from: Option<String>,
    #[serde(default)]
    scale: Option<f64>,
    #[serde(default)]
    offset: Option<f64>,
}

type At<'a> = dyn Fn(&JsonPath, String) -> SweepError + 'a;

fn overrides(
    list: &[OverrideJson],
    path: &JsonPath,
    rules: &OverrideRules,
    at: &At,
) -> Result<Vec<RecordOverride>, SweepError> {
    list.iter()
        .enumerate()
        .map(|(k, o)| one_override(o, &path.index(k), rules, at))
        .collect()
}

fn one_override(
    o: &OverrideJson,
    path: &JsonPath,
    rules: &OverrideRules,
    at: &At,
) -> Result<RecordOverride, SweepError> {
    if !o.pointer.starts_with('/') {
        return Err(at(
            &path.key("pointer"),
            format!(
                "expected a JSON pointer starting with `/` (e.g. /shapes/0/corner/2), got \"{}\"",
                o.pointer
            ),
        ));
    }
    if let Some((template, doc)) = rules.template {
        if doc.pointer(&o.pointer).is_none() {
            return Err(at(
                &path.key("pointer"),
                format!(
                    "{} names no value in the template {} (a pointer must name an existing value)",
                    o.pointer,
                    template.display()
                ),
            ));
        }
    }
    if rules.pose_from_record && names_eye_placement(&o.pointer) {
        return Err(at(
            &path.key("pointer"),
            format!(
                "{} is replaced by the record's pose (`\"pose\": \"from-record\"`): drop the override or the pose",
                o.pointer
            ),
        ));
    }
    let value = match (&o.value, &o.from) {
        (Some(v), None) => {
            if o.scale.is_some() || o.offset.is_some() {
                return Err(at(path, "`scale` and `offset` apply to a value taken `from` the record, not to a fixed `value`".into()));
            }
            OverrideValue::Fixed(v.clone())
        }
        (None, Some(name)) => {
            let (scale, offset) = (o.scale.unwrap_or(1.0), o.offset.unwrap_or(0.0));
            for (field, x) in [("scale", scale), ("offset", offset)] {
                if !x.is_finite() {
                    return Err(at(
                        &path.key(field),
                        format!("expected a finite number, got {x}"),
                    ));
                }
            }
            OverrideValue::FromRecord {
                name: name.clone(),
                scale,
                offset,
            }
        }
        _ => {
            return Err(at(path, "give exactly one of `value` (the same for every record) and `from` (a record's named value, times `scale` plus `offset`)".into()));
        }
    };
    Ok(RecordOverride {
        pointer: o.pointer.clone(),
        value,
    })
}

fn selection(
    v: &serde_json::Value,
    path: &JsonPath,
    at: &At,
) -> Result<RecordSelection, SweepError> {
    use serde_json::Value;
    let expected =
        "expected \"all\", a list of record indices or {\"value\": NAME, \"min\": .., \"max\": ..}";
    match v {
        Value::String(s) if s == "all" => Ok(RecordSelection::All),
        Value::Array(items) => {
            if items.is_empty() {
                return Err(at(path, "the list of records is empty".into()));
            }
            let mut indices = Vec::with_capacity(items.len());
            for (k, item) in items.iter().enumerate() {
                let Some(i) = item.as_u64().and_then(|i| u32::try_from(i).ok()) else {
                    return Err(at(
                        &path.index(k),
                        format!("expected a record index (a whole number from 0), got {item}"),
                    ));
                };
                if indices.contains(&i) {
                    return Err(at(&path.index(k), format!("record {i} is listed twice")));
                }
                indices.push(i);
            }
            Ok(RecordSelection::Indices(indices))
        }
        Value::Object(map) => {
            if let Some(unknown) = map
                .keys()
                .find(|k| !["value", "min", "max"].contains(&k.as_str()))
            {
                return Err(at(
                    &path.key(unknown),
                    format!("unknown field `{unknown}`, expected `value`, `min` or `max`"),
                ));
            }
            let Some(name) = map.get("value").and_then(Value::as_str) else {
                return Err(at(
                    path,
                    "a record range needs `value`: the name of the record value it filters on"
                        .into(),
                ));
            };
            let bound = |key: &str| -> Result<Option<f64>, SweepError> {
                match map.get(key) {
                    None | Some(Value::Null) => Ok(None),
                    Some(b) => b
                        .as_f64()
                        .map(Some)
                        .ok_or_else(|| at(&path.key(key), format!("expected a number, got {b}"))),
                }
            };
            let (min, max) = (bound("min")?, bound("max")?);
            match (min, max) {
                (None, None) => Err(at(path, "a record range needs `min`, `max` or both".into())),
                (Some(lo), Some(hi)) if lo > hi => Err(at(
                    &path.key("max"),
                    format!("`max` ({hi}) is below `min` ({lo}): the range is empty"),
                )),
                _ => Ok(RecordSelection::ValueRange {
                    value: name.to_string(),
                    min,
                    max,
                }),
            }
        }
        other => Err(at(path, format!("{expected}, got {other}"))),
    }
}
