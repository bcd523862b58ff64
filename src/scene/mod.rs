//! Scene files: the JSON format, loading with located errors, validation and mesh import.
//!
//! `load` reads a file; `parse` does the same from text already in memory. Both return a
//! [`Scene`] whose numbers are all checked, or a [`SceneError`] naming the file, the JSON path,
//! the line and column, and what was expected.

mod build;
mod error;
pub mod file;
mod locate;
mod mesh;
mod model;
mod values;

pub use build::{DEFAULT_MAX_BOUNCES, DEFAULT_SAMPLES, MAX_BOUNCE_LAYERS, check_memory};
pub use error::SceneError;
pub use locate::JsonPath;
pub use model::{
    ConvexRegion, Emission, Eye, Light, Material, Region, RenderDefaults, Response, Scene,
};

use std::path::Path;

/// Default ceiling on the memory a result may take; `--memory-limit` changes it.
pub const DEFAULT_MEMORY_LIMIT_BYTES: u64 = 4 << 30;

/// Read and validate a scene file with the default memory limit. Mesh paths are relative to the
/// scene file's folder.
pub fn load(file: &Path) -> Result<Scene, SceneError> {
    load_with_limit(file, DEFAULT_MEMORY_LIMIT_BYTES)
}

/// As [`load`], refusing scenes whose result would need more than `memory_limit_bytes`.
pub fn load_with_limit(file: &Path, memory_limit_bytes: u64) -> Result<Scene, SceneError> {
    let bytes = std::fs::read(file).map_err(|source| SceneError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let before = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let column = before.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
        SceneError::Syntax {
            file: file.to_path_buf(),
            line,
            column,
            message: "the file is not UTF-8 text".to_string(),
        }
    })?;
    parse_with_limit(file, &text, memory_limit_bytes)
}

/// Validate scene text; `file` names it in errors and anchors relative mesh paths.
pub fn parse(file: &Path, text: &str) -> Result<Scene, SceneError> {
    parse_with_limit(file, text, DEFAULT_MEMORY_LIMIT_BYTES)
}

/// As [`parse`] with a memory limit for the result.
pub fn parse_with_limit(
    file: &Path,
    text: &str,
    memory_limit_bytes: u64,
) -> Result<Scene, SceneError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let parsed = serde_path_to_error::deserialize::<_, file::SceneFile>(&mut de)
        .map_err(|err| (JsonPath::from_serde(err.path()), err.into_inner()))
        .and_then(|f| de.end().map(|()| f).map_err(|e| (JsonPath::root(), e)));
    let scene_file = match parsed {
        Ok(f) => f,
        Err((path, inner)) => {
            let (mut line, mut column) = (inner.line(), inner.column());
            let message = strip_position(&inner.to_string());
            let mut path = path;
            // An error reported at an object came from a tagged object serde read whole: point at
            // the field inside it if one can be told, else at the object's start, not past its end.
            let at = locate::locate_offset(text, &path);
            let is_object = text.as_bytes().get(at) == Some(&b'{');
            if inner.classify() == serde_json::error::Category::Data && is_object {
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
            return Err(match inner.classify() {
                serde_json::error::Category::Data => SceneError::Field {
                    file: file.to_path_buf(),
                    path: path.to_string(),
                    line,
                    column,
                    message,
                },
                _ => SceneError::Syntax {
                    file: file.to_path_buf(),
                    line,
                    column,
                    message,
                },
            });
        }
    };
    let source = build::Source { file, text };
    build::build(scene_file, &source, text.as_bytes(), memory_limit_bytes)
}

/// serde_json appends " at line L column C"; the error type prints the position itself.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}
