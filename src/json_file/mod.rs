//! Loading JSON files into typed values, with errors that say where: the file, the line and
//! column, the JSON path of the value and what was wrong (`FILE:LINE:COL: at `path`: message`).
//!
//! Every part that reads JSON (scenes, sensor files, rendered TPRFs, capture manifests, the
//! calibration data, convergence references) goes through [`load`], or [`read_text`] then
//! [`parse`] when it needs the text too. Checks made after parsing point at their value again with
//! [`JsonError::at`].

mod error;
mod locate;
mod path;
mod read;

pub use error::{JsonError, LoadError};
pub use path::{JsonPath, Segment};
pub use read::{JsonKind, read_bytes, read_text};

use serde::de::DeserializeOwned;
use serde_json::error::Category;
use std::path::Path;

/// A value read from a file, with the file's text (for checks that locate values later).
#[derive(Debug)]
pub struct Loaded<T> {
    pub value: T,
    pub text: String,
}

/// Read `file` (within `kind`'s size limit) and deserialize it as a `T`.
pub fn load<T: DeserializeOwned>(file: &Path, kind: &JsonKind) -> Result<Loaded<T>, LoadError> {
    let text = read_text(file, kind)?;
    let value = parse(file, &text)?;
    Ok(Loaded { value, text })
}

/// Deserialize `text` as a `T`, refusing trailing data; `file` names the text in errors.
pub fn parse<T: DeserializeOwned>(file: &Path, text: &str) -> Result<T, JsonError> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize::<_, T>(&mut de)
        .map_err(|err| (JsonPath::from_serde(err.path()), err.into_inner()))
        .and_then(|value| de.end().map(|()| value).map_err(|e| (JsonPath::root(), e)))
        .map_err(|(path, inner)| located(file, text, path, &inner))
}

/// As [`parse`], for bytes that should be UTF-8 text.
pub fn parse_bytes<T: DeserializeOwned>(file: &Path, bytes: &[u8]) -> Result<T, JsonError> {
    parse(file, read::utf8_text(file, bytes)?)
}

/// The located error for serde_json's `inner`, raised at `path`.
fn located(file: &Path, text: &str, mut path: JsonPath, inner: &serde_json::Error) -> JsonError {
    let (mut line, mut column) = (inner.line(), inner.column());
    let message = strip_position(&inner.to_string());
    if inner.classify() != Category::Data {
        return JsonError::new(file, (line, column), None, message);
    }
    // An error reported at an object came from a tagged object serde read whole (or a missing
    // field): point at the field inside it if one can be told, else at the object's start, not
    // past its end.
    let at = locate::locate_offset(text, &path);
    if text.as_bytes().get(at) == Some(&b'{') {
        if let Some(name) = message
            .strip_prefix("duplicate name `")
            .and_then(|r| r.split('`').next())
        {
            // Raised while streaming, at the repeated key itself: keep the position.
            path = path.key(name);
        } else {
            if let Some(field) = locate::refine_inside_object(text, &path, &message) {
                path = field;
            }
            (line, column) = locate::locate(text, &path);
        }
    }
    JsonError::new(file, (line, column), Some(path), message)
}

/// serde_json appends " at line L column C"; the error prints the position itself.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Doc {
        #[allow(dead_code)]
        bins: Vec<Bin>,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields, tag = "type", rename_all = "snake_case")]
    enum Bin {
        Width {
            #[allow(dead_code)]
            width_m: f64,
        },
    }

    fn error_of(text: &str) -> String {
        parse::<Doc>(Path::new("d.json"), text)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_wrong_value_names_file_line_column_and_path() {
        let text = "{\n  \"bins\": [\n    {\"type\": \"width\", \"width_m\": \"x\"}\n  ]\n}";
        assert_eq!(
            error_of(text),
            "d.json:3:5: at `bins[0]`: invalid type: string \"x\", expected f64"
        );
    }

    #[test]
    fn an_unknown_field_in_a_tagged_object_is_pointed_at() {
        // Column 25 is the unknown field's value, `2`: positions point at values.
        let text = "{\"bins\": [{\"type\": \"width\",\n \"width_m\": 1, \"widht\": 2}]}";
        assert_eq!(
            error_of(text),
            "d.json:2:25: at `bins[0].widht`: unknown field `widht`, expected `width_m`"
        );
    }

    #[test]
    fn a_missing_field_points_at_the_object_not_past_it() {
        assert_eq!(
            error_of("{\n}\n"),
            "d.json:1:1: at `(document root)`: missing field `bins`"
        );
    }

    #[test]
    fn text_that_is_not_json_says_so() {
        assert_eq!(
            error_of("{\"bins\": [],}"),
            "d.json:1:13: the file is not valid JSON: trailing comma"
        );
        assert_eq!(
            error_of("{\"bins\": []} x"),
            "d.json:1:14: the file is not valid JSON: trailing characters"
        );
        let err = parse_bytes::<Doc>(Path::new("d.json"), b"{\n \"bins\xff\": []}")
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "d.json:2:7: the file is not valid JSON: the file is not UTF-8 text"
        );
    }
}
