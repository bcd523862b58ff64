//! A scene file used as a template: values replaced at JSON pointers (RFC 6901, e.g.
//! `/shapes/0/corner/2`) before the scene is validated, so one file serves every record of a
//! sweep (a plane moved to each measured distance, an eye placed at each recorded pose).

use super::error::SceneError;
use std::path::Path;

/// One replacement: the value at `pointer` becomes `value`. The pointer must name a value that
/// exists in the template (an override that misses would silently simulate the wrong scene).
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    pub pointer: String,
    pub value: serde_json::Value,
}

/// The template's text with every override applied, in order. `file` names the template in
/// errors. The result is validated as any scene is (`scene::parse`), so a value of the wrong
/// type is refused there with the template's name.
pub fn apply_overrides(
    file: &Path,
    text: &str,
    overrides: &[Override],
) -> Result<String, SceneError> {
    if overrides.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: serde_json::Value =
        crate::json_file::parse(file, text).map_err(SceneError::Json)?;
    for o in overrides {
        let slot = doc
            .pointer_mut(&o.pointer)
            .ok_or_else(|| SceneError::Override {
                file: file.to_path_buf(),
                pointer: o.pointer.clone(),
                problem: "names no value in the template (a pointer must name an existing \
                          value, e.g. /shapes/0/corner/2)"
                    .into(),
            })?;
        *slot = o.value.clone();
    }
    Ok(serde_json::to_string_pretty(&doc).expect("a JSON value always serialises"))
}

/// Parse the template with `overrides` applied into a validated scene.
pub fn parse_with_overrides(
    file: &Path,
    text: &str,
    overrides: &[Override],
) -> Result<super::Scene, SceneError> {
    let text = apply_overrides(file, text, overrides)?;
    super::parse(file, &text)
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLANE: &str = include_str!("../../scenes/tmf8820-plane.json");

    #[test]
    fn an_override_moves_the_eye_and_light() {
        let file = Path::new("scenes/tmf8820-plane.json");
        let o = |p: &str, v: f64| Override {
            pointer: p.into(),
            value: serde_json::json!(v),
        };
        let scene = parse_with_overrides(
            file,
            PLANE,
            &[o("/eye/position/2", 0.3), o("/lights/0/position/2", 0.3)],
        )
        .unwrap();
        assert_eq!(scene.eye.position.z, 0.3);
    }

    #[test]
    fn a_pointer_that_misses_is_refused_by_name() {
        let file = Path::new("scenes/tmf8820-plane.json");
        let err = apply_overrides(
            file,
            PLANE,
            &[Override {
                pointer: "/eye/positon/2".into(),
                value: serde_json::json!(0.3),
            }],
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("/eye/positon/2") && err.contains("tmf8820-plane.json"),
            "{err}"
        );
    }
}
