//! Writing a file so that it is either absent or whole: a temporary name in the same folder,
//! fsync, rename over the final name, fsync of the folder.

use super::CaptureError;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `dir/name` atomically.
pub fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), CaptureError> {
    write_file_with(dir, name, |file| file.write_all(bytes))
}

/// Write `dir/name` atomically from what `fill` writes, through a buffer: a large file (a long
/// capture's `capture.json`) is never held whole in memory.
pub fn write_file_with(
    dir: &Path,
    name: &str,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), CaptureError> {
    let target = dir.join(name);
    // A leading dot and the process id: never mistaken for a data file, never shared by two writers.
    let temporary = dir.join(format!(".{name}.partial-{}", std::process::id()));
    let io = |action: &'static str| {
        let path = target.clone();
        move |source| CaptureError::Io {
            path,
            action,
            source,
        }
    };
    let file = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(&temporary)
        .map_err(io("creating a temporary file"))?;
    let mut buffered = std::io::BufWriter::with_capacity(1 << 16, file);
    let written = fill(&mut buffered)
        .and_then(|()| buffered.into_inner().map_err(|e| e.into_error()))
        .and_then(|file| file.sync_all())
        .map_err(io("writing"));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&temporary);
        return Err(e);
    }
    std::fs::rename(&temporary, &target).map_err(io("moving the finished file into place"))?;
    // The rename itself is durable only once the folder is synced (a no-op where unsupported).
    if let Ok(folder) = File::open(dir) {
        let _ = folder.sync_all();
    }
    Ok(())
}
