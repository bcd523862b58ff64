//! Errors from loading a scene: each names the file, and where a value is at fault its JSON path,
//! line and column, and what was expected.

use crate::json_file::{JsonError, LoadError};
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file cannot be read, or is far too large to be a scene.
    #[error(transparent)]
    Load(#[from] LoadError),

    /// Located in the file: text that is not JSON, a value of the wrong type or out of range, an
    /// unknown or missing field, or one that does not fit the rest of the scene (an unknown
    /// material, a degenerate shape, a mesh file that cannot be read).
    #[error(transparent)]
    Json(#[from] JsonError),

    #[error(
        "{file}: the result would need {needed} of memory ({bins} bins x {pixels} pixels x {layers} layers), more than the limit of {limit}; use fewer bins or pixels, fewer bounce layers (at most 1000), or raise --memory-limit-mib"
    )]
    TooLarge {
        file: PathBuf,
        needed: String,
        limit: String,
        bins: String,
        pixels: String,
        layers: usize,
    },

    #[error(
        "{file}: {requested} bounce layers requested; at most {max} can be reported separately (light scattered more often is still counted, in the last layer)"
    )]
    TooManyLayers {
        file: PathBuf,
        requested: usize,
        max: usize,
    },

    /// A record's scene that cannot be made from the template: a value the record lacks, a
    /// pointer that names nothing, a pose that is missing or not rigid.
    #[error("{file}: {record}: {problem}")]
    Record {
        file: PathBuf,
        record: String,
        problem: String,
    },

    /// A template override whose pointer names nothing in the template.
    #[error("{file}: override {pointer}: {problem}")]
    Override {
        file: PathBuf,
        pointer: String,
        problem: String,
    },
}
