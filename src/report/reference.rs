//! The reference a convergence study measures against: a closed form, or a render read back from
//! the JSON `tprf render -o FILE.json` writes.

use crate::json_file::{self, JsonError};
use crate::scene::Scene;
use crate::tprf::Tprf;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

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
    /// The relative L1 error the reference itself is expected to have, from its own standard
    /// errors (`None` for a closed form): errors of renders measured against it cannot fall much
    /// below this. For Gaussian bins E|x - truth| = sqrt(2 / pi) sigma, so it is
    /// sqrt(2 / pi) sum sigma / sum |ref|.
    pub noise_rel_l1: Option<f64>,
    /// Standard error of each value of `total` (`None` for a closed form).
    pub total_std_error: Option<Vec<f64>>,
    /// Things a user should know, e.g. that the reference came from a different scene file.
    pub warnings: Vec<String>,
}

/// Expected relative L1 error of values with standard errors `std_error`.
fn expected_rel_l1(values: &[f64], std_error: impl Iterator<Item = f64>) -> Option<f64> {
    let mass: f64 = values.iter().map(|v| v.abs()).sum();
    let spread: f64 = std_error.sum();
    (mass > 0.0 && spread > 0.0).then(|| (2.0 / std::f64::consts::PI).sqrt() * spread / mass)
}

#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error("not a JSON file as written by `tprf render SCENE -o FILE.json`: {0}")]
    Format(JsonError),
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
            noise_rel_l1: expected_rel_l1(
                &tprf.total,
                tprf.total_error.iter().map(|&e| f64::from(e)),
            ),
            total_std_error: Some(tprf.total_error.iter().map(|&e| f64::from(e)).collect()),
            warnings: Vec::new(),
        }
    }

    /// Read a render's JSON (`text`, named `name` in messages) and check it describes `scene`:
    /// the same time axis, pixel layout and quantity.
    pub fn from_json(text: &str, name: &str, scene: &Scene) -> Result<Self, ReferenceError> {
        let doc: RenderDoc =
            json_file::parse(Path::new(name), text).map_err(ReferenceError::Format)?;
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
        let total_std_error = match doc.total_std_error {
            Some(rows) => Some(flatten("total_std_error", rows)?),
            None => None,
        };
        let noise_rel_l1 = total_std_error
            .as_ref()
            .and_then(|sigma| expected_rel_l1(&total, sigma.iter().copied()));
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
            description: format!("{method} render{samples}"),
            total,
            layers,
            method: Some(method),
            seed: doc.seed,
            noise_rel_l1,
            total_std_error,
            warnings,
        })
    }

    /// The reference for the whole image's response: every pixel's bins (`bins` per pixel)
    /// summed, standard errors added in quadrature. Summing averages the per-pixel noise away,
    /// so a reference too noisy to judge pixels by can still judge the image's time profile.
    pub fn summed_over_pixels(&self, bins: usize) -> Reference {
        let sigma = self.total_std_error.as_ref().map(|s| {
            sum_over_pixels(&s.iter().map(|x| x * x).collect::<Vec<_>>(), bins)
                .into_iter()
                .map(f64::sqrt)
                .collect::<Vec<_>>()
        });
        let total = sum_over_pixels(&self.total, bins);
        Reference {
            description: format!("{}, summed over the image's pixels", self.description),
            noise_rel_l1: sigma
                .as_ref()
                .and_then(|s| expected_rel_l1(&total, s.iter().copied())),
            total,
            layers: self
                .layers
                .iter()
                .map(|l| l.as_ref().map(|v| sum_over_pixels(v, bins)))
                .collect(),
            method: self.method.clone(),
            seed: self.seed,
            total_std_error: sigma,
            warnings: self.warnings.clone(),
        }
    }
}

/// Per-pixel histograms of `bins` bins each, laid end to end, summed bin by bin.
pub fn sum_over_pixels(values: &[f64], bins: usize) -> Vec<f64> {
    let mut out = vec![0.0; bins];
    for pixel in values.chunks(bins.max(1)) {
        out.iter_mut().zip(pixel).for_each(|(o, v)| *o += v);
    }
    out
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
    total_std_error: Option<Vec<Vec<f64>>>,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::{Provenance, to_json};
    use crate::render::{Method, RenderSettings, render};
    use std::path::Path;

    #[test]
    fn a_render_read_back_from_json_is_the_same_reference() {
        let text = include_str!("../../scenes/plane.json");
        let scene = crate::scene::parse(Path::new("plane.json"), text).unwrap();
        let settings = RenderSettings {
            samples: 256,
            max_bounces: 4,
            ..RenderSettings::default()
        };
        let (tprf, stats) = render(&scene, Method::Path, &settings, &|_| {}).unwrap();
        let provenance = Provenance {
            scene_file: "plane.json".into(),
            scene_sha256: scene.sha256.clone(),
            description: String::new(),
            method: "path".into(),
            seed: 0,
            wall_seconds: 0.0,
            stats,
        };
        let json = to_json(&tprf, &provenance).to_string();
        let read = Reference::from_json(&json, "plane-ref.json", &scene).unwrap();
        let made = Reference::from_tprf(&tprf, read.description.clone(), "path", 0);
        // serde_json's default float parsing can be off by an ulp: compare to 1e-15.
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| (x - y).abs() <= 1e-15 * x.abs().max(y.abs()))
        };
        assert!(same(&read.total, &made.total));
        assert_eq!(read.layers.len(), made.layers.len());
        for (a, b) in read.layers.iter().zip(&made.layers) {
            assert!(same(a.as_ref().unwrap(), b.as_ref().unwrap()));
        }
        assert_eq!((&read.method, read.seed), (&made.method, made.seed));
        assert!(read.noise_rel_l1.unwrap() > 0.0);
        assert!(read.warnings.is_empty());

        let other = text.replace("\"count\": 220", "\"count\": 221");
        let other = crate::scene::parse(Path::new("other.json"), &other).unwrap();
        let err = Reference::from_json(&json, "plane-ref.json", &other).unwrap_err();
        assert!(err.to_string().contains("time axis"), "{err}");
    }

    #[test]
    fn summing_over_pixels_adds_values_and_their_errors_in_quadrature() {
        let r = Reference {
            description: "test".into(),
            total: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            layers: vec![None, Some(vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0])],
            method: Some("path".into()),
            seed: Some(0),
            noise_rel_l1: None,
            total_std_error: Some(vec![0.3, 0.0, 0.0, 0.4, 0.0, 0.0]),
            warnings: Vec::new(),
        };
        let s = r.summed_over_pixels(3);
        assert_eq!(s.total, vec![5.0, 7.0, 9.0]);
        assert_eq!(s.layers[1], Some(vec![3.0, 3.0, 3.0]));
        let sigma = s.total_std_error.unwrap();
        assert!((sigma[0] - 0.5).abs() < 1e-15 && sigma[1] == 0.0);
        // sqrt(2 / pi) * 0.5 / 21.
        let expected = (2.0 / std::f64::consts::PI).sqrt() * 0.5 / 21.0;
        assert!((s.noise_rel_l1.unwrap() - expected).abs() < 1e-15);
    }
}
