//! A capture's files written through the one atomic writer ([`crate::files::write_atomically`]),
//! its errors as the capture's own.

use super::CaptureError;
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `dir/name` atomically: whole or not at all, never through a planted link.
pub fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), CaptureError> {
    write_file_with(dir, name, |file| file.write_all(bytes))
}

/// Write `dir/name` atomically from what `fill` writes, through the one writer's buffer: a
/// large file (a long capture's `capture.json`) is never held whole in memory.
pub fn write_file_with(
    dir: &Path,
    name: &str,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), CaptureError> {
    let as_capture_error = |e: crate::files::WriteError| CaptureError::Io {
        path: e.path,
        action: e.action,
        source: e.source,
    };
    let target = dir.join(name);
    let mut file = crate::files::AtomicFile::create(&target).map_err(as_capture_error)?;
    fill(&mut file).map_err(|source| CaptureError::Io {
        path: target.clone(),
        action: "writing",
        source,
    })?;
    file.commit().map_err(as_capture_error)
}
