//! The reference a convergence study measures against: a closed form, or a render read back from
//! the JSON `tprf render -o FILE.json` writes.

use crate::scene::Scene;
use crate::tprf::Tprf;
use serde::Deserialize;
use std::collections::BTreeMap;

/// Values to compare renders with, in the scene's shape: pixel-major, `pixels * bins`.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// One line naming the reference, for plot titles and messages.
    pub description: String,
    pub total: Vec<f64>,
    /// `layers[k]` is bounce k when the reference knows it.
    pub layers: Vec<Option<Vec<f64>>>,
    /// Solver and seed of a rendered reference (`None` for a closed form): a path render with the
    /// same seed shares its samples with the reference and would look more accurate than it is.
    pub method: Option<String>,
    pub seed: Option<u64>,
    /// Things a user should know, e.g. that the reference came from a different scene file.
    pub warnings: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error("not a JSON file as written by `tprf render SCENE -o FILE.json`: {0}")]
    Format(#[from] serde_json::Error),
    /// The reference does not describe the scene's bins, pixels or quantity.
    #[error("{0}")]
    Mismatch(String),
    /// `--reference analytic` on a scene no closed form covers; says why.
    #[error("{0}")]
    NotAnalytic(String),
}

impl Reference {
    /// A render used as the reference, e.g. one just made at high effort.
    pub fn from_tprf(tprf: &Tprf, description: String, method: &str, seed: u64) -> Self {
        Reference {
            description,
            total: tprf.total.clone(),
            layers: (0..=tprf.max_bounce)
                .map(|k| Some(tprf.layers[k].clone()))
                .collect(),
            method: Some(method.to_string()),
            seed: Some(seed),
            warnings: Vec::new(),
        }
    }

    /// Read a render's JSON (`text`, named `name` in messages) and check it describes `scene`:
    /// the same time axis, pixel layout and quantity.
    pub fn from_json(text: &str, name: &str, scene: &Scene) -> Result<Self, ReferenceError> {
        let doc: RenderDoc = serde_json::from_str(text)?;
        let axis = scene.eye.axis;
        let layout = scene.eye.layout;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * axis.width_m.abs().max(1e-300);
        let file_axis = &doc.time_axis;
        if file_axis.count != axis.count
            || !close(file_axis.start_m, axis.start_m)
            || !close(file_axis.width_m, axis.width_m)
        {
            return Err(ReferenceError::Mismatch(format!(
                "{name}: its time axis ({} bins of {} m from {} m) is not the scene's ({} bins of {} m from {} m); render the reference from this scene",
                file_axis.count,
                file_axis.width_m,
                file_axis.start_m,
                axis.count,
                axis.width_m,
                axis.start_m
            )));
        }
        if (doc.pixels.width, doc.pixels.height) != (layout.width, layout.height) {
            return Err(ReferenceError::Mismatch(format!(
                "{name}: it has {} x {} pixels ({} in all), the scene's eye has {} x {} ({}); render the reference from this scene",
                doc.pixels.width,
                doc.pixels.height,
                doc.pixels.width * doc.pixels.height,
                layout.width,
                layout.height,
                layout.count()
            )));
        }
        let quantity = scene.eye.response.quantity().name();
        if let Some(q) = &doc.quantity {
            if q != quantity {
                return Err(ReferenceError::Mismatch(format!(
                    "{name}: it holds {q}, the scene's eye measures {quantity}"
                )));
            }
        }
        let flatten = |what: &str, rows: Vec<Vec<f64>>| -> Result<Vec<f64>, ReferenceError> {
            if rows.len() != layout.count() || rows.iter().any(|r| r.len() != axis.count) {
                return Err(ReferenceError::Mismatch(format!(
                    "{name}: `{what}` is not [{} pixels][{} bins]",
                    layout.count(),
                    axis.count
                )));
            }
            Ok(rows.concat())
        };
        let total = flatten("total", doc.total)?;
        let mut layers: Vec<Option<Vec<f64>>> = Vec::new();
        for (key, rows) in doc.layers {
            let Some(k) = key
                .strip_prefix("bounce_")
                .and_then(|k| k.parse::<usize>().ok())
            else {
                continue;
            };
            let values = flatten(&format!("layers.{key}"), rows)?;
            if layers.len() <= k {
                layers.resize(k + 1, None);
            }
            layers[k] = Some(values);
        }
        let mut warnings = Vec::new();
        if let Some(sha) = doc.scene.as_ref().and_then(|s| s.sha256.as_deref()) {
            if sha != scene.sha256 {
                warnings.push(format!(
                    "{name} was rendered from a scene file with other contents (SHA-256 {}…, this one {}…)",
                    &sha[..sha.len().min(12)],
                    &scene.sha256[..scene.sha256.len().min(12)]
                ));
            }
        }
        let method = doc.method.unwrap_or_else(|| "unknown".to_string());
        let samples = doc
            .samples_per_pixel
            .map(|s| format!(", {s} samples per pixel"))
            .unwrap_or_default();
        Ok(Reference {
            description: format!("{name} ({method}{samples})"),
            total,
            layers,
            method: Some(method),
            seed: doc.seed,
            warnings,
        })
    }
}

/// The parts of `output::to_json`'s document a reference needs; other fields are ignored.
#[derive(Deserialize)]
struct RenderDoc {
    method: Option<String>,
    seed: Option<u64>,
    samples_per_pixel: Option<u64>,
    quantity: Option<String>,
    scene: Option<SceneDoc>,
    time_axis: AxisDoc,
    pixels: PixelsDoc,
    total: Vec<Vec<f64>>,
    #[serde(default)]
    layers: BTreeMap<String, Vec<Vec<f64>>>,
}

#[derive(Deserialize)]
struct SceneDoc {
    sha256: Option<String>,
}

#[derive(Deserialize)]
struct AxisDoc {
    start_m: f64,
    width_m: f64,
    count: usize,
}

#[derive(Deserialize)]
struct PixelsDoc {
    width: usize,
    height: usize,
}
