//! Reading a JSON file's text: bounded in size, and checked to be UTF-8 with the position of the
//! first bad byte. The file is opened by [`crate::files::read_input`], which refuses what is not
//! a regular file.

use super::error::{JsonError, LoadError};
use std::path::Path;

/// What a file is called in messages and the most bytes it may have.
#[derive(Debug, Clone, Copy)]
pub struct JsonKind {
    /// E.g. "scene file": read as "cannot read the scene file".
    pub what: &'static str,
    pub max_bytes: u64,
}

/// The text of `file`, refusing files larger than `kind.max_bytes`.
pub fn read_text(file: &Path, kind: &JsonKind) -> Result<String, LoadError> {
    let bytes = read_bytes(file, kind)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        not_utf8(file, &e.as_bytes()[..valid])
    })?;
    Ok(text)
}

/// The bytes of `file`, refusing files larger than `kind.max_bytes` (for sources that are not
/// all text, such as the importers' zip files).
pub fn read_bytes(file: &Path, kind: &JsonKind) -> Result<Vec<u8>, LoadError> {
    use crate::files::InputError;
    crate::files::read_input(file, kind.what, kind.max_bytes, true).map_err(|e| match e {
        InputError::Read { source, .. } => LoadError::Read {
            file: file.to_path_buf(),
            what: kind.what,
            source,
        },
        InputError::Oversized { .. } => LoadError::Oversized {
            file: file.to_path_buf(),
            what: kind.what,
            max_bytes: kind.max_bytes,
        },
        other => LoadError::Input(other),
    })
}

/// `bytes` as text, or the located error at the first byte that is not UTF-8.
pub(super) fn utf8_text<'a>(file: &Path, bytes: &'a [u8]) -> Result<&'a str, JsonError> {
    std::str::from_utf8(bytes).map_err(|e| not_utf8(file, &bytes[..e.valid_up_to()]))
}

/// The error for text that stops being UTF-8 after `valid` bytes.
fn not_utf8(file: &Path, valid: &[u8]) -> JsonError {
    let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
    let column = valid.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
    JsonError::new(
        file,
        (line, column),
        None,
        "the file is not UTF-8 text".to_string(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: JsonKind = JsonKind {
        what: "test file",
        max_bytes: 8,
    };

    #[test]
    fn files_beyond_the_limit_are_refused_and_missing_ones_named() {
        let dir = tempfile::tempdir().unwrap();
        let at_limit = dir.path().join("eight.json");
        std::fs::write(&at_limit, b"[1,2,30]").unwrap();
        assert_eq!(read_text(&at_limit, &SMALL).unwrap(), "[1,2,30]");
        let over = dir.path().join("nine.json");
        std::fs::write(&over, b"[1,2,300]").unwrap();
        let err = read_text(&over, &SMALL).unwrap_err().to_string();
        assert!(
            err.contains("nine.json: the test file is larger than 8 bytes"),
            "{err}"
        );
        let missing = dir.path().join("none.json");
        let err = read_text(&missing, &SMALL).unwrap_err().to_string();
        assert!(
            err.contains("none.json: cannot read the test file: "),
            "{err}"
        );
    }
}
