//! Errors from loading a scene: each names the file, the JSON path, the line and column, and what
//! was expected.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{file}: cannot read the scene file: {source}")]
    Read {
        file: PathBuf,
        source: std::io::Error,
    },

    #[error("{file}:{line}:{column}: the file is not valid JSON: {message}")]
    Syntax {
        file: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },

    /// A value of the wrong type or out of range, an unknown or missing field.
    #[error("{file}:{line}:{column}: at `{path}`: {message}")]
    Field {
        file: PathBuf,
        path: String,
        line: usize,
        column: usize,
        message: String,
    },

    /// A mesh file referenced by the scene cannot be read or parsed.
    #[error("{file}:{line}:{column}: at `{path}`: mesh `{mesh}`: {message}")]
    Mesh {
        file: PathBuf,
        path: String,
        line: usize,
        column: usize,
        mesh: PathBuf,
        message: String,
    },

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
}
