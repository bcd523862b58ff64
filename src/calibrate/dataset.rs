//! Reading the TMF8820 plane-distance capture (`distance_data.json` + `zone_spec.json`) into typed
//! records, with errors naming the file, the record and the field.

use crate::json_file::{self, JsonKind, LoadError};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Zones of the TMF8820 in its 3x3 mode and bins per histogram.
pub const ZONES: usize = 9;
pub const BINS: usize = 128;

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file cannot be read, is not JSON, or has a field of the wrong type or missing.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The records file is not the robot rig's record format (the importer's located error).
    #[error(transparent)]
    Records(#[from] crate::import::ImportError),
    #[error("{file}: record {record}: {message}")]
    Record {
        file: PathBuf,
        record: usize,
        message: String,
    },
}

/// One record of the sweep: the plane's distance and the 9 zone histograms plus the reference.
#[derive(Debug, Clone)]
pub struct Record {
    pub distance_m: f64,
    pub hists: Vec<Vec<f64>>,
    pub reference: Vec<f64>,
}

/// A zone's field of view: angular rectangle from the optical axis, radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoneFov {
    pub x_rad: [f64; 2],
    pub y_rad: [f64; 2],
}

#[derive(Debug, Clone)]
pub struct Sweep {
    pub records: Vec<Record>,
    pub zones: Vec<ZoneFov>,
}

// zone_spec.json is someone else's format: only the fields used are declared, others ignored.
#[derive(Deserialize)]
struct ZoneSpecFile {
    center: [f64; 2],
    width: f64,
    height: f64,
}

/// What the capture's files are called in messages, and a size far beyond the real ones.
const CAPTURE_FILE: JsonKind = JsonKind {
    what: "TMF8820 capture file",
    max_bytes: 1 << 32,
};

fn read_json<T: serde::de::DeserializeOwned>(file: &Path) -> Result<T, DatasetError> {
    Ok(json_file::load(file, &CAPTURE_FILE)?.value)
}

/// Read the sweep from its folder.
pub fn load(folder: &Path) -> Result<Sweep, DatasetError> {
    let data_file = folder.join("distance_data.json");
    let zone_file = folder.join("zone_spec.json");
    // The records are the robot rig's JSON, read by the one parser of that format (the
    // `tmf8820-json` importer), which checks counts, shapes and poses.
    let bytes = json_file::read_bytes(&data_file, &CAPTURE_FILE)?;
    let parsed = crate::import::tmf8820_json::parse(&bytes, &data_file)?;
    let specs: Vec<ZoneSpecFile> = read_json(&zone_file)?;
    if specs.len() != ZONES {
        return Err(DatasetError::Record {
            file: zone_file,
            record: 0,
            message: format!("expected {ZONES} zones, found {}", specs.len()),
        });
    }
    let zones = specs
        .iter()
        .map(|z| ZoneFov {
            x_rad: [z.center[0] - 0.5 * z.width, z.center[0] + 0.5 * z.width],
            y_rad: [z.center[1] - 0.5 * z.height, z.center[1] + 0.5 * z.height],
        })
        .collect();
    let mut records = Vec::with_capacity(parsed.len());
    for (i, r) in parsed.into_iter().enumerate() {
        let bad = |message: String| DatasetError::Record {
            file: data_file.clone(),
            record: i,
            message,
        };
        let frame = r.frame;
        let distance_m = frame.parameters.values.get("distance_m").copied();
        let Some(distance_m) = distance_m.filter(|d| d.is_finite() && *d > 0.0) else {
            return Err(bad(format!(
                "dist_to_plane {distance_m:?} is not a positive distance (the calibration needs the plane's distance of every record)"
            )));
        };
        if frame.zones.len() != ZONES || frame.zones.iter().any(|h| h.len() != BINS) {
            return Err(bad(format!("hists must be {ZONES} x {BINS} counts")));
        }
        let Some(reference) = frame.reference.filter(|r| r.len() == BINS) else {
            return Err(bad(format!("reference_hist must have {BINS} counts")));
        };
        records.push(Record {
            distance_m,
            hists: frame.zones,
            reference,
        });
    }
    Ok(Sweep { records, zones })
}
