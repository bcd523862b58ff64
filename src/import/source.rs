//! Reading an import's source file: a regular file only (a FIFO or a device could block or never
//! end), bounded in size, through `json_file`'s bounded reader.

use super::ImportError;
use crate::json_file::{self, JsonKind, LoadError};
use std::path::Path;

/// Far beyond any real source (the TMF8820 sweep's JSON is 2.9 MB), small enough for memory.
pub const MAX_SOURCE_BYTES: u64 = 1 << 30;

/// The bytes of `file`, refused if it is not a regular file or larger than the limit.
pub fn read_source(file: &Path) -> Result<Vec<u8>, ImportError> {
    let metadata = std::fs::metadata(file).map_err(|source| ImportError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    if !metadata.is_file() {
        return Err(ImportError::Unreadable {
            file: file.to_path_buf(),
            message: "is not a regular file (a folder, FIFO or device cannot be imported)".into(),
        });
    }
    let kind = JsonKind {
        what: "import source",
        max_bytes: MAX_SOURCE_BYTES,
    };
    json_file::read_bytes(file, &kind).map_err(|e| match e {
        LoadError::Read { source, .. } => ImportError::Read {
            file: file.to_path_buf(),
            source,
        },
        other => ImportError::Unreadable {
            file: file.to_path_buf(),
            message: other.to_string(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_and_missing_files_are_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let err = read_source(dir.path()).unwrap_err().to_string();
        assert!(err.contains("is not a regular file"), "{err}");
        let err = read_source(&dir.path().join("none"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("none: cannot read the source"), "{err}");
        let file = dir.path().join("x.csv");
        std::fs::write(&file, b"0,1\n").unwrap();
        assert_eq!(read_source(&file).unwrap(), b"0,1\n");
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("mkfifo unavailable; skipped");
            return;
        }
        let err = read_source(&fifo).unwrap_err().to_string();
        assert!(err.contains("is not a regular file"), "{err}");
    }
}
