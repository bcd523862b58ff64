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

pub use build::{DEFAULT_MAX_BOUNCES, DEFAULT_SAMPLES, check_memory};
pub use error::SceneError;
pub use locate::JsonPath;
pub use model::{Emission, Eye, Light, Material, Region, RenderDefaults, Response, Scene};

use std::path::Path;

/// Default ceiling on the memory a result may take; `--memory-limit` changes it.
pub const DEFAULT_MEMORY_LIMIT_BYTES: u64 = 4 << 30;

/// Read and validate a scene file. Mesh paths are relative to the scene file's folder.
pub fn load(file: &Path) -> Result<Scene, SceneError> {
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
    parse(file, &text)
}

/// Validate scene text; `file` names it in errors and anchors relative mesh paths.
pub fn parse(file: &Path, text: &str) -> Result<Scene, SceneError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let parsed = serde_path_to_error::deserialize::<_, file::SceneFile>(&mut de)
        .map_err(|err| (JsonPath::from_serde(err.path()), err.into_inner()))
        .and_then(|f| de.end().map(|()| f).map_err(|e| (JsonPath::root(), e)));
    let scene_file = match parsed {
        Ok(f) => f,
        Err((path, inner)) => {
            let (line, column) = (inner.line(), inner.column());
            let message = strip_position(&inner.to_string());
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
    let scene = build::build(scene_file, &source, text.as_bytes())?;
    check_memory(
        &scene,
        file,
        scene.defaults.max_bounces,
        DEFAULT_MEMORY_LIMIT_BYTES,
    )?;
    Ok(scene)
}

/// serde_json appends " at line L column C"; the error type prints the position itself.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}
