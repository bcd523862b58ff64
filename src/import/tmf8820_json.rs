//! `tprf import tmf8820-json`: the robot-rig JSON records of an ams TMF8820 (a list of records,
//! each with `hists` 9 x 128, `reference_hist` 128, `pose` 4 x 4 sensor-to-world, `distances`
//! (the chip's own results), `temperature` inside it, `time_captured`, and in the plane sweep
//! `dist_to_plane`), into a histogram capture. Other robot-rig data sets have the same record
//! shape with a pose and no distance, so every field but `hists` is optional.
//!
//! It checks at least what `calibrate::dataset` checks of the same file (a positive finite
//! distance, 9 x 128 counts, 128 reference counts), with located errors: file, line and column,
//! and the JSON path of the record and field.

use super::{ImportError, imported};
use crate::capture::{
    BinWidth, ChipFrameInfo, FrameSource, HistogramFrame, HistogramHeader, HistogramSummary,
    HistogramWriter, OnChipResult, RecordParameters, check_pose,
};
use crate::json_file::{self, JsonError, JsonPath};
use serde::Deserialize;
use std::path::Path;

pub const IMPORTER: &str = "tmf8820-json";
/// The TMF8820 in its 3x3 mode: 9 zones, 128 bins, and the optical reference.
pub const ZONES: usize = 9;
pub const BINS: usize = 128;

// The records are someone else's format: unknown fields (joint angles, ...) are allowed and
// kept only in the bundle's copy of the source.
#[derive(Deserialize)]
struct RecordFile {
    hists: Vec<Vec<f64>>,
    #[serde(default)]
    reference_hist: Option<Vec<f64>>,
    #[serde(default)]
    pose: Option<[[f64; 4]; 4]>,
    #[serde(default)]
    distances: Option<Vec<ChipDistances>>,
    #[serde(default)]
    dist_to_plane: Option<f64>,
    #[serde(default)]
    time_captured: Option<f64>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct ChipDistances {
    temperature: f64,
    num_valid_results: u32,
    I2C_address: u32,
    tick: u64,
    measurement_num: u64,
    depths_1: Vec<f64>,
    depths_2: Vec<f64>,
    confs_1: Vec<f64>,
    confs_2: Vec<f64>,
}

/// One record, parsed and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub frame: HistogramFrame,
    pub chip: Option<ChipFrameInfo>,
    pub source_time: Option<f64>,
}

/// Parse and check the records in `bytes` (`file` names them in errors).
pub fn parse(bytes: &[u8], file: &Path) -> Result<Vec<Record>, ImportError> {
    let text = std::str::from_utf8(bytes).map_err(|_| {
        // The located not-UTF-8 error comes from the JSON reader itself.
        match json_file::parse_bytes::<serde_json::Value>(file, bytes) {
            Err(e) => ImportError::Json(e),
            Ok(_) => ImportError::at(file, "text", "not UTF-8"),
        }
    })?;
    let raw: Vec<RecordFile> = json_file::parse(file, text)?;
    if raw.is_empty() {
        return Err(ImportError::at(file, "records", "the list has no records"));
    }
    let has_reference = raw[0].reference_hist.is_some();
    let mut records = Vec::with_capacity(raw.len());
    for (i, r) in raw.into_iter().enumerate() {
        let at = |field: JsonPath, message: String| {
            ImportError::Json(JsonError::at(file, text, &field, message))
        };
        let record = JsonPath::root().index(i);
        if r.hists.len() != ZONES {
            return Err(at(
                record.key("hists"),
                format!(
                    "record {i}: hists must be {ZONES} x {BINS} counts, found {} zones",
                    r.hists.len()
                ),
            ));
        }
        for (z, h) in r.hists.iter().enumerate() {
            if h.len() != BINS {
                return Err(at(
                    record.key("hists").index(z),
                    format!("record {i}: zone {z} has {} bins, expected {BINS}", h.len()),
                ));
            }
            if let Some(b) = h.iter().position(|c| !(c.is_finite() && *c >= 0.0)) {
                return Err(at(
                    record.key("hists").index(z).index(b),
                    format!("record {i}: count {} is not a non-negative number", h[b]),
                ));
            }
        }
        match &r.reference_hist {
            Some(h) if !has_reference => {
                return Err(at(
                    record.key("reference_hist"),
                    format!(
                        "record {i} has a reference_hist but record 0 has none ({} counts)",
                        h.len()
                    ),
                ));
            }
            None if has_reference => {
                return Err(at(
                    record,
                    format!("record {i}: missing reference_hist (record 0 has one)"),
                ));
            }
            Some(h) if h.len() != BINS => {
                return Err(at(
                    record.key("reference_hist"),
                    format!(
                        "record {i}: reference_hist must have {BINS} counts, found {}",
                        h.len()
                    ),
                ));
            }
            Some(h) => {
                if let Some(b) = h.iter().position(|c| !(c.is_finite() && *c >= 0.0)) {
                    return Err(at(
                        record.key("reference_hist").index(b),
                        format!("record {i}: count {} is not a non-negative number", h[b]),
                    ));
                }
            }
            None => {}
        }
        if let Some(d) = r.dist_to_plane
            && !(d.is_finite() && d > 0.0)
        {
            return Err(at(
                record.key("dist_to_plane"),
                format!("record {i}: dist_to_plane {d} is not a positive distance"),
            ));
        }
        if let Some(pose) = &r.pose {
            check_pose(pose).map_err(|e| at(record.key("pose"), format!("record {i}: {e}")))?;
        }
        let (chip, on_chip, temperature_c) = match r.distances.as_deref() {
            None | Some([]) => (None, Vec::new(), None),
            Some([d]) => {
                let path = record.key("distances").index(0);
                let results = chip_results(d)
                    .map_err(|(field, m)| at(path.key(field), format!("record {i}: {m}")))?;
                let info = ChipFrameInfo {
                    i2c_address: d.I2C_address,
                    measurement_number: d.measurement_num,
                    valid_results: d.num_valid_results,
                    tick: d.tick,
                };
                (Some(info), results, Some(d.temperature))
            }
            Some(more) => {
                return Err(at(
                    record.key("distances"),
                    format!(
                        "record {i}: {} chip results; one per record is read",
                        more.len()
                    ),
                ));
            }
        };
        let mut values = std::collections::BTreeMap::new();
        if let Some(d) = r.dist_to_plane {
            values.insert("distance_m".to_string(), d);
        }
        records.push(Record {
            frame: HistogramFrame {
                index: i as u32 + 1,
                acquired_utc: None,
                zones: r.hists,
                reference: r.reference_hist,
                on_chip,
                temperature_c,
                parameters: RecordParameters {
                    pose: r.pose,
                    values,
                },
            },
            chip,
            source_time: r.time_captured,
        });
    }
    Ok(records)
}

/// The chip's two targets per zone (depths in mm, confidences), every one kept: the chip writes
/// a confidence of 0 where it found nothing, and a reader filters on it.
fn chip_results(d: &ChipDistances) -> Result<Vec<OnChipResult>, (&'static str, String)> {
    let mut results = Vec::new();
    for (target, depths, confs, names) in [
        (1, &d.depths_1, &d.confs_1, ("depths_1", "confs_1")),
        (2, &d.depths_2, &d.confs_2, ("depths_2", "confs_2")),
    ] {
        for (field, list) in [(names.0, depths), (names.1, confs)] {
            if list.len() != ZONES {
                return Err((
                    field,
                    format!("{field} has {} zones, expected {ZONES}", list.len()),
                ));
            }
            if let Some(v) = list.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return Err((
                    field,
                    format!("{field} holds {v}, not a non-negative number"),
                ));
            }
        }
        for zone in 0..ZONES {
            results.push(OnChipResult {
                zone: zone as u32 + 1,
                target,
                distance_m: depths[zone] / 1000.0,
                confidence: confs[zone],
            });
        }
    }
    Ok(results)
}

/// Import `source` into a new bundle at `dir`; `bin_width` when the user knows it.
pub fn import(
    source: &Path,
    dir: &Path,
    bin_width: BinWidth,
) -> Result<HistogramSummary, ImportError> {
    let bytes = super::read_source(source)?;
    let records = parse(&bytes, source)?;
    let header = HistogramHeader {
        resource: format!("import:{IMPORTER}:{}", source.display()),
        sensor_model: "tmf8820".to_string(),
        bins: BINS,
        bin_width,
        zones: ZONES,
        zone_grid: Some([3, 3]),
        reference: records[0].frame.reference.is_some(),
        frames_requested: None,
    };
    let mut writer =
        HistogramWriter::create(dir, header, Some((imported(IMPORTER, source), &bytes)))?;
    for (i, r) in records.iter().enumerate() {
        let frame_source = FrameSource {
            chip: r.chip,
            source_time: r.source_time,
            source_position: Some(format!("record {i}")),
            raw: None,
        };
        writer.add_frame(&r.frame, frame_source)?;
    }
    Ok(writer.finish()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn record(hists: &str) -> String {
        format!(
            r#"[{{"hists": {hists}, "reference_hist": {ref_}, "dist_to_plane": 0.2,
              "pose": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}]"#,
            ref_ = serde_json::to_string(&vec![1; BINS]).unwrap()
        )
    }

    #[test]
    fn a_short_zone_names_the_record_and_field() {
        let mut hists = vec![vec![0u32; BINS]; ZONES];
        hists[4].pop();
        let text = record(&serde_json::to_string(&hists).unwrap());
        let err = parse(text.as_bytes(), Path::new("d.json"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("at `[0].hists[4]`") && err.contains("127 bins"),
            "{err}"
        );
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = parse(&bytes, Path::new("d.json"));
        }
    }
}
