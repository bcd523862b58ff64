//! The importers' error: the source file, where in it (record or line, and field), and what is
//! wrong; or a failure to read the source or write the bundle.

use crate::capture::CaptureError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The source is not what its format says, at `place` (e.g. "line 12, field 3 (d0)").
    #[error("{}: {place}: {message}", file.display())]
    Source {
        file: PathBuf,
        place: String,
        message: String,
    },
    /// A JSON source, located by line, column and JSON path.
    #[error(transparent)]
    Json(#[from] crate::json_file::JsonError),
    #[error("{}: cannot read the source: {source}", file.display())]
    Read {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {message}", file.display())]
    Unreadable { file: PathBuf, message: String },
    #[error(transparent)]
    Capture(#[from] CaptureError),
}

impl ImportError {
    pub(crate) fn at(
        file: &std::path::Path,
        place: impl Into<String>,
        message: impl Into<String>,
    ) -> ImportError {
        ImportError::Source {
            file: file.to_path_buf(),
            place: place.into(),
            message: message.into(),
        }
    }
}
