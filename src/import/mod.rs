//! Importers: measurements made with other tools, turned into capture bundles so that `replay`
//! and `compare` read one format. One file per source format, each a pure parser from bytes
//! with located errors (file, record or line, field) and a writer through `capture`'s writers.
//!
//! - [`tmf8820_json`]: the robot-rig JSON records of the TMF8820 (histogram kind);
//! - [`ams_text`]: the ams TMF882x Arduino driver's serial text stream (histogram kind);
//! - [`sigrok_csv`] and [`sigrok_sr`]: sigrok-cli's CSV and `.sr` sessions (scope kind);
//! - [`plain_csv`]: a CSV of time and value (scope kind).

pub mod ams_text;
mod error;
pub mod plain_csv;
mod scope_import;
pub mod sigrok_csv;
pub mod sigrok_sr;
mod source;
pub mod tmf8820_json;

pub use error::ImportError;
pub use scope_import::{ImportedChannel, ScopeImport, write_scope_import};
pub use source::{MAX_SOURCE_BYTES, read_source};

use crate::capture::Imported;
use std::path::Path;

/// The record of an import for the bundle (the checksum and copy name are filled in by the
/// writer from the bytes it copies).
pub(crate) fn imported(importer: &str, source: &Path) -> Imported {
    Imported {
        importer: importer.to_string(),
        source: source.display().to_string(),
        source_sha256: String::new(),
        source_bytes: 0,
        source_copy: String::new(),
    }
}
