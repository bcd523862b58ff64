//! The capture bundle on disk, `captures/NAME/`: `capture.json` (what was measured, how, and a
//! SHA-256 of every data file), one `waveform-NNNN.csv` (`t_s,value_v`) and one
//! `waveform-NNNN.bin` (the instrument's own sample bytes) per shot.
//!
//! Writing ([`CaptureWriter`]) is atomic shot by shot, so an interrupted capture keeps every shot
//! already taken and says `complete: false`; reading ([`read_capture`]) checks every checksum and
//! every row, and names the file and what is wrong with it.

mod atomic;
mod clock;
mod manifest;
mod reader;
mod writer;

pub use atomic::write_file as write_file_atomically;
pub use clock::utc_now_rfc3339;
pub use manifest::{
    FORMAT_NAME, FORMAT_VERSION, Manifest, MockRig, Provenance, ScopeNoise, ShotRecord, SignalModel,
};
pub use reader::{Capture, Shot, parse_manifest, parse_waveform_csv, read_capture};
pub use writer::CaptureWriter;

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
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}
