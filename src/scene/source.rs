//! Where a scene's text came from, to turn a JSON path into an error naming file, line and
//! column, and the file's vectors read as geometry. Every part of the scene builder uses these.

use super::error::SceneError;
use super::file::Vec3File;
use crate::geometry::Vec3;
use crate::json_file::{JsonError, JsonPath};
use std::path::Path;

/// Where the text came from, to turn a JSON path into a located error.
pub(super) struct Source<'a> {
    pub file: &'a Path,
    pub text: &'a str,
}

impl Source<'_> {
    pub(super) fn error(&self, path: &JsonPath, message: impl Into<String>) -> SceneError {
        SceneError::Json(JsonError::at(self.file, self.text, path, message))
    }
}

pub(super) fn vec3(v: Vec3File) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

/// `v` normalised; a zero-length (or overflowing) vector is an error at `path`.
pub(super) fn unit(src: &Source, path: &JsonPath, v: Vec3File) -> Result<Vec3, SceneError> {
    let v = vec3(v);
    let len = v.length();
    if len > 0.0 && len.is_finite() {
        Ok(v / len)
    } else {
        Err(src.error(path, "expected a direction, got a zero-length vector"))
    }
}
