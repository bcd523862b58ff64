//! The capture bundle on disk, `captures/NAME/`: `capture.json` (what was measured, how, and a
//! SHA-256 of every data file) and the data files of its kind. A scope capture has one
//! `waveform-NNNN.csv` (`t_s,value_v`) and one `waveform-NNNN.bin` (the instrument's own sample
//! bytes) per shot; a histogram capture one `histogram-NNNN.csv` (counts per bin per zone) per
//! frame, with `histogram-NNNN.raw.txt` (the source's lines) where the source had lines and
//! `gap-NNNN.raw.txt` for stretches that made no frame, and for a live line stream the whole
//! stream as it arrived (`stream.raw.txt`). An imported capture keeps a copy of its source
//! (`source.<ext>`).
//!
//! Writing ([`CaptureWriter`], [`HistogramWriter`]) is atomic shot by shot and frame by frame,
//! so an interrupted capture keeps everything already taken and says `complete: false`; reading
//! ([`read_capture`]) checks every checksum and every row, and names the file and what is wrong.

mod atomic;
mod clock;
mod histogram;
mod histogram_csv;
mod histogram_writer;
mod manifest;
mod pulser_record;
mod reader;
mod record_spool;
mod text_limits;
mod writer;

pub use atomic::write_file as write_file_atomically;
pub use clock::utc_now_rfc3339;
pub use histogram::{
    BINARY_STREAM_LOG_FILE, BinWidth, ChipFrameInfo, FrameRecord, GapRecord, HistogramCapture,
    HistogramFrame, HistogramManifest, OnChipResult, POSE_TOLERANCE, RecordParameters,
    STREAM_LOG_FILE, StreamLog, check_pose,
};
pub use histogram_csv::parse_frame_csv;
pub use histogram_writer::{FrameSource, HistogramHeader, HistogramSummary, HistogramWriter};
pub use manifest::{
    CaptureKind, FORMAT_NAME, FORMAT_VERSION, IMPORTERS, Imported, Manifest, MockRig,
    OLDEST_FORMAT_VERSION, Provenance, RecordedError, ScopeManifest, ScopeNoise, ShotRecord,
    SignalModel,
};
pub use pulser_record::{FireRecord, PulseRecord, PulserLimits, PulserRecord, TriggerRecord};
pub use reader::{Capture, CaptureData, Shot, parse_manifest, parse_waveform_csv, read_capture};
pub use writer::{CaptureWriter, check_bundle_target};

use std::path::PathBuf;

pub const MANIFEST_FILE: &str = "capture.json";

#[derive(Debug, thiserror::Error)]
pub enum CaptureError {
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    #[error("{path}: already holds a capture; choose another name or remove it first")]
    Exists { path: PathBuf },
    /// `capture.json` is not JSON or not a manifest: located in the file.
    #[error(transparent)]
    Manifest(crate::json_file::JsonError),
    #[error("{path}: {problem}")]
    Corrupt { path: PathBuf, problem: String },
    /// What a writer was asked to record does not fit the capture (nothing was written).
    #[error("{path}: {problem}")]
    Refused { path: PathBuf, problem: String },
    /// A bundle file that is not a regular file of the bundle's own folder (a symbolic link, a
    /// FIFO, a device), or larger than it can be.
    #[error(transparent)]
    Input(#[from] crate::files::InputError),
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    hex_string(&sha2::Sha256::digest(bytes))
}

/// A digest in lower-case hex.
fn hex_string(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}
