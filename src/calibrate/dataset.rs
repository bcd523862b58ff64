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

// Only the fields used are declared; the files carry more (pose, joint angles, chip distances),
// so these structs ignore unknown fields on purpose: the files are someone else's format.
#[derive(Deserialize)]
struct RecordFile {
    dist_to_plane: f64,
    hists: Vec<Vec<f64>>,
    reference_hist: Vec<f64>,
}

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
    let raw: Vec<RecordFile> = read_json(&data_file)?;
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
    let mut records = Vec::with_capacity(raw.len());
    for (i, r) in raw.into_iter().enumerate() {
        let bad = |message: String| DatasetError::Record {
            file: data_file.clone(),
            record: i,
            message,
        };
        if !(r.dist_to_plane.is_finite() && r.dist_to_plane > 0.0) {
            return Err(bad(format!(
                "dist_to_plane {} is not a positive distance",
                r.dist_to_plane
            )));
        }
        if r.hists.len() != ZONES || r.hists.iter().any(|h| h.len() != BINS) {
            return Err(bad(format!("hists must be {ZONES} x {BINS} counts")));
        }
        if r.reference_hist.len() != BINS {
            return Err(bad(format!("reference_hist must have {BINS} counts")));
        }
        records.push(Record {
            distance_m: r.dist_to_plane,
            hists: r.hists,
            reference: r.reference_hist,
        });
    }
    Ok(Sweep { records, zones })
}
