//! Writing a file so that it is either absent or whole: a temporary name in the same folder,
//! fsync, rename over the final name, fsync of the folder.

use super::CaptureError;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `dir/name` atomically.
pub fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), CaptureError> {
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
    let mut file = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(&temporary)
        .map_err(io("creating a temporary file"))?;
    let written = file
        .write_all(bytes)
        .and_then(|()| file.sync_all())
        .map_err(io("writing"));
    drop(file);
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
