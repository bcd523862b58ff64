//! Scene files: the JSON format, loading with located errors, validation and mesh import.
//!
//! `load` reads a file; `parse` does the same from text already in memory. Both return a
//! [`Scene`] whose numbers are all checked, or a [`SceneError`] naming the file, the JSON path,
//! the line and column, and what was expected.

mod build;
mod error;
mod eye;
mod field_of_view;
pub mod file;
mod lights;
mod memory;
mod mesh;
mod mesh_materials;
mod model;
mod shapes;
mod source;
pub mod sweep;
pub mod template;
mod values;

pub use build::{DEFAULT_MAX_BOUNCES, DEFAULT_SAMPLES};
pub use error::SceneError;
pub use memory::{MAX_BOUNCE_LAYERS, check_memory};
pub use model::{
    ConvexRegion, Emission, Eye, Light, Material, Region, RenderDefaults, Response, Scene,
};

use crate::json_file::{self, JsonKind};
use std::path::Path;

/// Default ceiling on the memory a result may take; `--memory-limit` changes it.
pub const DEFAULT_MEMORY_LIMIT_BYTES: u64 = 4 << 30;

/// Read and validate a scene file with the default memory limit. Mesh paths are relative to the
/// scene file's folder.
pub fn load(file: &Path) -> Result<Scene, SceneError> {
    load_with_limit(file, DEFAULT_MEMORY_LIMIT_BYTES)
}

/// What a scene file is called in messages, and a size far beyond any real one (meshes live in
/// their own files).
const SCENE_FILE: JsonKind = JsonKind {
    what: "scene file",
    max_bytes: 1 << 30,
};

/// A scene file's text as [`load`] reads it (a regular file only, bounded in size), for the
/// commands that keep the text (a sweep's template, a comparison's scene).
pub fn read_text(file: &Path) -> Result<String, json_file::LoadError> {
    json_file::read_text(file, &SCENE_FILE)
}

/// As [`load`], refusing scenes whose result would need more than `memory_limit_bytes`.
pub fn load_with_limit(file: &Path, memory_limit_bytes: u64) -> Result<Scene, SceneError> {
    let text = json_file::read_text(file, &SCENE_FILE)?;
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
    let scene_file: file::SceneFile = json_file::parse(file, text)?;
    let source = source::Source { file, text };
    build::build(scene_file, &source, text.as_bytes(), memory_limit_bytes)
}
