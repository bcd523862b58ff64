//! A capture's files written through the one atomic writer ([`crate::files::write_atomically`]),
//! its errors as the capture's own.

use super::CaptureError;
use std::path::Path;

/// Write `bytes` to `dir/name` atomically: whole or not at all, never through a planted link.
pub fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), CaptureError> {
    crate::files::write_atomically(&dir.join(name), bytes).map_err(|e| CaptureError::Io {
        path: e.path,
        action: e.action,
        source: e.source,
    })
}
