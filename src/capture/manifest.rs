//! `capture.json`: the typed record of a capture, written after every shot.

use crate::device::mock::Provenance;
use crate::device::scope::{Dialect, SampleEncoding, ScopeSettings, VoltsFormula};
use crate::device::scpi::Identity;
use serde::{Deserialize, Serialize};

pub const FORMAT_NAME: &str = "tprf-capture";
pub const FORMAT_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format: String,
    pub format_version: u32,
    pub tool_version: String,
    /// True only once every requested shot is on disk.
    pub complete: bool,
    /// Why the capture stopped early, when it did.
    pub interruption: Option<String>,
    pub shots_requested: u32,
    pub started_utc: String,
    pub ended_utc: Option<String>,
    pub resource: String,
    pub instrument: Identity,
    pub dialect: Dialect,
    pub settings: ScopeSettings,
    /// Scene and sensor model, when the instrument was simulated in this process.
    pub simulated: Option<Provenance>,
    pub shots: Vec<ShotRecord>,
}

/// One shot: its files, their checksums, and how to read the raw bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShotRecord {
    pub index: u32,
    pub acquired_utc: String,
    pub channel: u8,
    pub points: usize,
    /// Time of sample 0 relative to the trigger, sample interval, and its inverse.
    pub t0_s: f64,
    pub dt_s: f64,
    pub sample_rate_hz: f64,
    pub units: String,
    pub encoding: SampleEncoding,
    /// The vendor formula and scale factors that turn the raw codes into `units`.
    pub formula: VoltsFormula,
    /// The preamble exactly as the instrument sent it.
    pub preamble: String,
    pub csv: String,
    pub csv_sha256: String,
    pub bin: String,
    pub bin_sha256: String,
}

/// The data file names of shot `index` (1-based).
pub(crate) fn shot_file_names(index: u32) -> (String, String) {
    (
        format!("waveform-{index:04}.csv"),
        format!("waveform-{index:04}.bin"),
    )
}
