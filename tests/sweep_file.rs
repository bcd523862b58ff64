//! Sweep files: the shipped TMF8820 plane sweep reads into the plan it says, selects the records
//! the issue names from the real data's distances, and gives each record its scene; malformed
//! sweeps are refused at the value at fault, with its line.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tprf::scene::sweep::{self, RecordSelection, SweepError};
use tprf::scene::template::{OverrideValue, Record};

fn example() -> PathBuf {
    common::repo_path("scenes/sweeps/tmf8820-plane.json")
}

#[test]
fn the_tmf8820_sweep_reads_into_its_plan() {
    let plan = sweep::load(&example()).unwrap_or_else(|e| panic!("{e}"));
    let dir = common::repo_path("scenes/sweeps");
    assert_eq!(plan.template, dir.join("../tmf8820-plane.json"));
    assert_eq!(plan.parameter.as_deref(), Some("distance_m"));
    assert_eq!(plan.groups.len(), 1);
    let g = &plan.groups[0];
    assert_eq!(g.capture, dir.join("../../captures/tmf8820-plane-sweep"));
    assert_eq!(
        g.records,
        RecordSelection::ValueRange {
            value: "distance_m".into(),
            min: Some(0.1),
            max: Some(0.4)
        }
    );
    assert_eq!(
        g.scored_apart,
        Some(RecordSelection::ValueRange {
            value: "distance_m".into(),
            min: None,
            max: Some(0.099)
        })
    );
    assert!(!g.scene.pose_from_record);
    let maps: Vec<(&str, f64, f64)> = g
        .scene
        .overrides
        .iter()
        .map(|o| match &o.value {
            OverrideValue::FromRecord {
                name,
                scale,
                offset,
            } => {
                assert_eq!(name, "distance_m");
                (o.pointer.as_str(), *scale, *offset)
            }
            other => panic!("{}: {other:?}", o.pointer),
        })
        .collect();
    assert_eq!(
        maps,
        [
            ("/eye/position/2", 1.0, 0.0),
            ("/lights/0/position/2", 1.0, 0.0),
            ("/eye/bins/start_m", 2.0, -0.02)
        ]
    );
}

/// The distances of the real plane data (read here as plain JSON, not through any tprf code):
/// the range keeps the 121 records from 0.10 to 0.40 m the issue names, both ends included.
#[test]
fn the_range_keeps_the_121_records_from_0_10_to_0_40_m() {
    let text = std::fs::read_to_string(common::repo_path(
        "captures/tmf8820-plane-distance/distance_data.json",
    ))
    .unwrap();
    let records: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    let values: Vec<BTreeMap<String, f64>> = records
        .iter()
        .map(|r| {
            BTreeMap::from([(
                "distance_m".to_string(),
                r["dist_to_plane"].as_f64().unwrap(),
            )])
        })
        .collect();
    let indexed: Vec<(u32, &BTreeMap<String, f64>)> = values
        .iter()
        .enumerate()
        .map(|(i, v)| (i as u32, v))
        .collect();
    let plan = sweep::load(&example()).unwrap();
    let chosen = plan.groups[0].records.select(&indexed).unwrap();
    assert_eq!(chosen.len(), 121);
    let d = |k: usize| values[chosen[k]]["distance_m"];
    assert_eq!((d(0), d(120)), (0.1, 0.4));
}

#[test]
fn each_record_gets_its_scene() {
    let plan = sweep::load(&example()).unwrap();
    let text = std::fs::read_to_string(&plan.template).unwrap();
    let values = BTreeMap::from([("distance_m".to_string(), 0.3)]);
    let record = Record {
        label: "record 118",
        pose: None,
        values: &values,
    };
    let scene = plan.groups[0]
        .scene
        .scene(&plan.template, &text, &record)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.eye.position.z, 0.3);
    assert!((scene.eye.axis.start_m - 0.58).abs() < 1e-12);
    let tprf::scene::Light::Point { position, .. } = scene.lights[0] else {
        panic!("a point light");
    };
    assert_eq!(position.z, 0.3);
}

#[test]
fn selections_by_index_and_their_errors() {
    let none = BTreeMap::new();
    let records: Vec<(u32, &BTreeMap<String, f64>)> = (0..5).map(|i| (i, &none)).collect();
    let pick = RecordSelection::Indices(vec![4, 1]);
    assert_eq!(pick.select(&records).unwrap(), vec![4, 1]);
    let err = RecordSelection::Indices(vec![7])
        .select(&records)
        .unwrap_err();
    assert!(err.contains("record 7"), "{err}");
    let by_value = RecordSelection::ValueRange {
        value: "distance_m".into(),
        min: None,
        max: Some(1.0),
    };
    let err = by_value.select(&records).unwrap_err();
    assert!(err.contains("record 0 has no value `distance_m`"), "{err}");
}

#[test]
fn an_entry_list_pairs_captures_with_their_own_overrides() {
    let text = r#"{
  "template": "x.json",
  "pose": "from-record",
  "overrides": [ { "pointer": "/shapes/0/corner/2", "value": -0.5 } ],
  "entries": [
    { "capture": "../captures/a", "record": 2, "values": { "albedo": 0.4 },
      "overrides": [ { "pointer": "/materials/table/albedo", "from": "albedo" } ] },
    { "capture": "../captures/b" }
  ]
}"#;
    let plan = sweep::parse(Path::new("sweeps/s.json"), text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(plan.template, Path::new("sweeps/x.json"));
    let [a, b] = &plan.groups[..] else {
        panic!("two groups")
    };
    assert_eq!(a.capture, Path::new("sweeps/../captures/a"));
    assert_eq!(a.records, RecordSelection::Indices(vec![2]));
    assert_eq!(a.scene.overrides.len(), 2);
    assert!(a.scene.pose_from_record && b.scene.pose_from_record);
    assert_eq!(b.records, RecordSelection::All);
    assert_eq!(b.scene.overrides.len(), 1);
    let own = BTreeMap::from([("albedo".to_string(), 0.5)]);
    let err = a.record_values(&own).unwrap_err();
    assert!(err.contains("`albedo`"), "{err}");
    assert_eq!(a.record_values(&BTreeMap::new()).unwrap()["albedo"], 0.4);
}

/// (what is wrong, the sweep text, the line of the defect, the JSON path, words of the message)
type Case = (
    &'static str,
    &'static str,
    usize,
    &'static str,
    &'static [&'static str],
);

#[rustfmt::skip]
const MALFORMED: &[Case] = &[
    ("pose word", "{\n \"template\": \"t.json\",\n \"capture\": \"c\",\n \"pose\": \"from-robot\"\n}", 4, "pose", &["\"from-record\" or null", "from-robot"]),
    ("value and from", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"overrides\": [\n  { \"pointer\": \"/a\", \"value\": 1, \"from\": \"d\" }\n ]\n}", 4, "overrides[0]", &["exactly one of `value`", "`from`"]),
    ("scale of a fixed value", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"overrides\": [\n  { \"pointer\": \"/a\", \"value\": 1, \"scale\": 2 }\n ]\n}", 4, "overrides[0]", &["`scale` and `offset`", "`from`"]),
    ("pointer without slash", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"overrides\": [\n  { \"pointer\": \"eye/position/2\", \"from\": \"d\" }\n ]\n}", 4, "overrides[0].pointer", &["starting with `/`", "eye/position/2"]),
    ("empty index list", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"records\": []\n}", 3, "records", &["list of records is empty"]),
    ("index twice", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"records\": [1,\n 2,\n 1]\n}", 5, "records[2]", &["record 1 is listed twice"]),
    ("negative index", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"records\": [-1]\n}", 3, "records[0]", &["record index", "-1"]),
    ("inverted range", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"records\": { \"value\": \"d\",\n  \"min\": 0.4,\n  \"max\": 0.1 }\n}", 5, "records.max", &["below `min`", "empty"]),
    ("range without bounds", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"records\": { \"value\": \"d\" }\n}", 3, "records", &["`min`, `max` or both"]),
    ("range field misspelt", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"records\": { \"value\": \"d\",\n \"maximum\": 1 }\n}", 4, "records.maximum", &["unknown field `maximum`"]),
    ("records word", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"records\": \"every\"\n}", 3, "records", &["expected \"all\""]),
    ("capture and entries", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"entries\": [ { \"capture\": \"d\" } ]\n}", 3, "entries", &["not both"]),
    ("records without capture", "{\n \"template\": \"t.json\",\n \"records\": \"all\"\n}", 3, "records", &["give the capture"]),
    ("no records at all", "{\n \"template\": \"t.json\"\n}", 1, "(document root)", &["`capture`", "`entries`"]),
    ("scored apart with entries", "{\n \"template\": \"t.json\",\n \"scored_apart\": \"all\",\n \"entries\": [ { \"capture\": \"d\" } ]\n}", 3, "scored_apart", &["selects records of `capture`"]),
    ("scored apart word", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"scored_apart\": \"near\"\n}", 3, "scored_apart", &["expected \"all\""]),
    ("unknown field", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"overides\": []\n}", 3, "overides", &["unknown field `overides`"]),
    ("mounting without poses", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"fit_geometry\": { \"mounting\": true }\n}", 3, "fit_geometry.mounting", &["correction to each record's pose", "from-record"]),
    ("nothing to fit", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"fit_geometry\": { }\n}", 3, "fit_geometry", &["nothing to fit"]),
    ("fitted length set by an override", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"overrides\": [ { \"pointer\": \"/shapes/0/corner/2\", \"value\": 0 } ],\n \"fit_geometry\": { \"scene\": [ { \"pointer\": \"/shapes/0/corner/2\" } ] }\n}", 4, "fit_geometry.scene[0].pointer", &["also set by an override"]),
    ("fitted eye placement", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"fit_geometry\": { \"scene\": [ { \"pointer\": \"/eye/position/2\" } ] }\n}", 3, "fit_geometry.scene[0].pointer", &["not the eye's placement"]),
    ("a light listed twice at the eye", "{\n \"template\": \"t.json\", \"capture\": \"c\",\n \"lights_at_eye\": [0, 0]\n}", 3, "lights_at_eye[1]", &["listed twice"]),
    ("placement under a record pose", "{\n \"template\": \"t.json\", \"pose\": \"from-record\",\n \"entries\": [ { \"capture\": \"c\",\n  \"overrides\": [ { \"pointer\": \"/eye/look_at/0\", \"value\": 1 } ] } ]\n}", 4, "entries[0].overrides[0].pointer", &["/eye/look_at/0", "record's pose"]),
];

fn check(
    file: &Path,
    result: Result<sweep::SweepPlan, SweepError>,
    case: &Case,
) -> Result<(), String> {
    let (what, _, line, path, words) = *case;
    let err = match result {
        Ok(_) => return Err(format!("{what}: accepted")),
        Err(e) => e.to_string(),
    };
    let mut problems = Vec::new();
    let prefix = format!("{}:{line}:", file.display());
    if !err.starts_with(&prefix) {
        problems.push(format!("not located at `{prefix}`"));
    }
    if !err.contains(&format!("at `{path}`: ")) {
        problems.push(format!("does not name `{path}`"));
    }
    problems.extend(
        words
            .iter()
            .filter(|w| !err.contains(*w))
            .map(|w| format!("does not say `{w}`")),
    );
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!("{what}: {err}\n  {}", problems.join("\n  ")))
    }
}

#[test]
fn malformed_sweeps_are_refused_at_the_value() {
    let file = Path::new("sweeps/bad.json");
    let failures: Vec<String> = MALFORMED
        .iter()
        .filter_map(|case| check(file, sweep::parse(file, case.1), case).err())
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_pointer_that_names_nothing_in_the_template_is_refused_on_load() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        common::repo_path("scenes/tmf8820-plane.json"),
        dir.path().join("plane.json"),
    )
    .unwrap();
    let file = dir.path().join("s.json");
    let text = "{\n \"template\": \"plane.json\", \"capture\": \"c\",\n \"overrides\": [\n  { \"pointer\": \"/shapes/1/corner/2\", \"from\": \"distance_m\" }\n ]\n}";
    std::fs::write(&file, text).unwrap();
    let case: Case = (
        "pointer names nothing",
        text,
        4,
        "overrides[0].pointer",
        &[
            "/shapes/1/corner/2 names no value in the template",
            "plane.json",
        ],
    );
    check(&file, sweep::load(&file), &case).unwrap();
    // Without reading the template the same text is a valid plan: parse reads nothing.
    assert!(sweep::parse(&file, text).is_ok());
    let missing = dir.path().join("t.json");
    std::fs::write(
        &missing,
        "{\n \"template\": \"nowhere.json\", \"capture\": \"c\"\n}",
    )
    .unwrap();
    let err = sweep::load(&missing).unwrap_err().to_string();
    assert!(
        err.contains("t.json: template:") && err.contains("nowhere.json"),
        "{err}"
    );
}

#[test]
fn the_posed_sweep_fits_the_mounting_and_table_and_refuses_a_light_the_template_lacks() {
    let file = common::repo_path("scenes/sweeps/tmf8820-plane-posed.json");
    let plan = sweep::load(&file).unwrap_or_else(|e| panic!("{e}"));
    let g = &plan.groups[0];
    assert!(g.scene.pose_from_record);
    assert_eq!(g.scene.lights_at_eye, vec![0]);
    let geometry = plan.geometry.expect("the posed sweep fits its geometry");
    assert!(geometry.mounting);
    assert_eq!(geometry.scene.len(), 1);
    assert_eq!(geometry.scene[0].pointer, "/shapes/0/corner/2");
    assert_eq!(geometry.scene[0].start_m, Some(-0.15));
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        common::repo_path("scenes/tmf8820-plane.json"),
        dir.path().join("plane.json"),
    )
    .unwrap();
    let bad = dir.path().join("s.json");
    let text = "{\n \"template\": \"plane.json\", \"capture\": \"c\",\n \"lights_at_eye\": [3]\n}";
    std::fs::write(&bad, text).unwrap();
    let case: Case = (
        "no such light",
        text,
        3,
        "lights_at_eye[0]",
        &["has 1 lights, so there is no light 3"],
    );
    check(&bad, sweep::load(&bad), &case).unwrap();
}
