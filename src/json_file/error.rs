//! The errors of reading a JSON file: one located error for every part, rendered
//! `FILE:LINE:COL: at `path`: message`, and the file-level errors before any JSON is seen.

use super::locate::locate;
use super::path::JsonPath;
use std::fmt;
use std::path::PathBuf;

/// A problem at a place in a JSON file. `path` is `None` when the text is not JSON at all (bad
/// syntax, not UTF-8, trailing data), since then no value can be named.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonError {
    pub file: PathBuf,
    pub line: usize,
    pub column: usize,
    pub path: Option<JsonPath>,
    pub message: String,
}

impl JsonError {
    /// The value at `path` in `text` (the parsed file's text) is wrong: found again by its path,
    /// for checks that run after parsing.
    pub fn at(
        file: &std::path::Path,
        text: &str,
        path: &JsonPath,
        message: impl Into<String>,
    ) -> Self {
        Self::new(file, locate(text, path), Some(path.clone()), message.into())
    }

    /// `path: None` for text that is not JSON.
    pub(super) fn new(
        file: &std::path::Path,
        (line, column): (usize, usize),
        path: Option<JsonPath>,
        message: String,
    ) -> Self {
        JsonError {
            file: file.to_path_buf(),
            line,
            column,
            path,
            message,
        }
    }
}

impl fmt::Display for JsonError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (file, line, column) = (self.file.display(), self.line, self.column);
        match &self.path {
            Some(path) => write!(f, "{file}:{line}:{column}: at `{path}`: {}", self.message),
            None => write!(
                f,
                "{file}:{line}:{column}: the file is not valid JSON: {}",
                self.message
            ),
        }
    }
}

impl std::error::Error for JsonError {}

/// Reading and deserializing a JSON file failed.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{}: cannot read the {what}: {source}", file.display())]
    Read {
        file: PathBuf,
        what: &'static str,
        source: std::io::Error,
    },
    #[error("{}: the {what} is larger than {max_bytes} bytes, more than any real one; is it the right file?", file.display())]
    Oversized {
        file: PathBuf,
        what: &'static str,
        max_bytes: u64,
    },
    /// Not a regular file (a FIFO, a device, a socket, a folder).
    #[error(transparent)]
    Input(crate::files::InputError),
    #[error(transparent)]
    Json(#[from] JsonError),
}
