//! Reading back the JSON that [`to_json`](super::to_json) writes, into a [`Tprf`], so a rendered
//! result can be sensed later (`tprf sense`). Errors name the file and the field.

use super::layer_names;
use crate::json_file::{self, JsonError, JsonKind, LoadError};
use crate::tprf::{LeftOut, PixelLayout, Quantity, TimeAxis, Tprf, std_error_f32};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file cannot be read or is far too large.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// Not JSON, or a field of the wrong type, unknown or missing: located in the file.
    #[error(transparent)]
    Json(#[from] JsonError),
    #[error("{file}: at `{path}`: {message}")]
    Shape {
        file: PathBuf,
        path: String,
        message: String,
    },
}

// The writer's document has more fields (scene, stats, ...); only these are needed here.
#[derive(Deserialize)]
struct Doc {
    quantity: String,
    max_bounce: usize,
    #[serde(default)]
    samples_per_pixel: u64,
    time_axis: Axis,
    pixels: Pixels,
    total: Vec<Vec<f64>>,
    #[serde(default)]
    total_std_error: Vec<Vec<f64>>,
    #[serde(default)]
    layers: BTreeMap<String, Vec<Vec<f64>>>,
}

#[derive(Deserialize)]
struct Axis {
    start_m: f64,
    width_m: f64,
    count: usize,
}

#[derive(Deserialize)]
struct Pixels {
    kind: String,
    width: usize,
    height: usize,
}

/// What a TPRF file is called in messages, and the most bytes one may have: a render's result is
/// held to `--memory-limit-mib` (4 GiB by default) and its JSON text takes a few times that.
const TPRF_FILE: JsonKind = JsonKind {
    what: "TPRF file",
    max_bytes: 1 << 36,
};

/// Read a TPRF JSON file written by `tprf render -o x.json`.
pub fn read_tprf_json(file: &Path) -> Result<Tprf, ReadError> {
    let text = json_file::read_text(file, &TPRF_FILE)?;
    parse_tprf_json(file, &text)
}

pub fn parse_tprf_json(file: &Path, text: &str) -> Result<Tprf, ReadError> {
    let doc: Doc = json_file::parse(file, text)?;
    let shape = |path: &str, message: String| ReadError::Shape {
        file: file.to_path_buf(),
        path: path.to_string(),
        message,
    };
    let a = &doc.time_axis;
    if !(a.start_m.is_finite() && a.width_m.is_finite() && a.width_m > 0.0) {
        return Err(shape(
            "time_axis",
            "start_m must be finite and width_m positive".into(),
        ));
    }
    let quantity = match doc.quantity.as_str() {
        q if q == Quantity::RadiantExposure.name() => Quantity::RadiantExposure,
        q if q == Quantity::Fluence.name() => Quantity::Fluence,
        q if q == Quantity::Radiance.name() => Quantity::Radiance,
        other => return Err(shape("quantity", format!("unknown quantity `{other}`"))),
    };
    let kind: &'static str = if doc.pixels.kind == "zone" {
        "zone"
    } else {
        "pixel"
    };
    let layout = PixelLayout {
        width: doc.pixels.width,
        height: doc.pixels.height,
        kind,
    };
    let pixel_count = layout.width.saturating_mul(layout.height);
    if doc.max_bounce > 100_000 {
        return Err(shape(
            "max_bounce",
            format!("{} is not plausible", doc.max_bounce),
        ));
    }
    let flatten = |path: &str, rows: &[Vec<f64>]| -> Result<Vec<f64>, ReadError> {
        if rows.len() != pixel_count {
            return Err(shape(
                path,
                format!("{} pixels, the layout says {pixel_count}", rows.len()),
            ));
        }
        let mut flat = Vec::with_capacity(pixel_count * a.count);
        for (p, row) in rows.iter().enumerate() {
            if row.len() != a.count {
                return Err(shape(
                    &format!("{path}[{p}]"),
                    format!("{} bins, the time axis says {}", row.len(), a.count),
                ));
            }
            if let Some(v) = row.iter().find(|v| !v.is_finite()) {
                return Err(shape(
                    &format!("{path}[{p}]"),
                    format!("value {v} is not finite"),
                ));
            }
            flat.extend_from_slice(row);
        }
        Ok(flat)
    };
    let axis = TimeAxis::from_path_m(a.start_m, a.width_m, a.count);
    let mut tprf = Tprf::zeros(axis, layout, quantity, 0);
    tprf.max_bounce = doc.max_bounce;
    tprf.total = flatten("total", &doc.total)?;
    tprf.samples_per_pixel = doc.samples_per_pixel;
    tprf.total_error = if doc.total_std_error.is_empty() {
        vec![0.0; tprf.total.len()]
    } else {
        let errors = flatten("total_std_error", &doc.total_std_error)?;
        if let Some(i) = errors.iter().position(|&e| e < 0.0) {
            let bins = a.count.max(1);
            return Err(shape(
                &format!("total_std_error[{}][{}]", i / bins, i % bins),
                format!("{} is negative; a standard error is not", errors[i]),
            ));
        }
        errors.into_iter().map(std_error_f32).collect()
    };
    let names = layer_names(doc.max_bounce);
    tprf.layers = names
        .iter()
        .map(|n| match doc.layers.get(n) {
            Some(rows) => flatten(&format!("layers.{n}"), rows),
            None => Ok(vec![0.0; tprf.total.len()]),
        })
        .collect::<Result<_, _>>()?;
    tprf.layer_error = vec![vec![0.0; tprf.total.len()]; names.len()];
    tprf.pixel_sum_variance = vec![0.0; pixel_count];
    tprf.left_out = LeftOut::default();
    Ok(tprf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::{Provenance, to_json};
    use crate::render::RenderStats;

    /// What the writer writes, the reader reads back bit for bit.
    #[test]
    fn the_writer_s_json_reads_back() {
        let axis = TimeAxis::from_path_m(1.5, 0.01, 4);
        let layout = PixelLayout {
            width: 3,
            height: 1,
            kind: "zone",
        };
        let mut t = Tprf::zeros(axis, layout, Quantity::RadiantExposure, 1);
        for (i, v) in t.total.iter_mut().enumerate() {
            *v = 0.1 * i as f64 + 1e-300;
        }
        t.layers[1] = t.total.clone();
        let prov = Provenance {
            scene_file: "s.json".into(),
            scene_sha256: "0".into(),
            description: "d".into(),
            method: "path".into(),
            seed: 0,
            wall_seconds: 0.0,
            stats: RenderStats::default(),
        };
        let text = serde_json::to_string(&to_json(&t, &prov)).unwrap();
        let back = parse_tprf_json(Path::new("x.json"), &text).unwrap();
        assert_eq!(back.total, t.total);
        assert_eq!(back.layers[1], t.layers[1]);
        assert_eq!(back.axis, t.axis);
        assert_eq!(back.pixels, t.pixels);
    }

    #[test]
    fn a_wrong_shape_is_named() {
        let text = r#"{"quantity":"fluence (isotropic)","max_bounce":0,"time_axis":{"start_m":0,"width_m":0.1,"count":3},
                      "pixels":{"kind":"pixel","width":1,"height":1},"total":[[1,2]]}"#;
        let err = parse_tprf_json(Path::new("x.json"), text)
            .unwrap_err()
            .to_string();
        assert!(err.contains("total[0]") && err.contains("2 bins"), "{err}");
        assert!(parse_tprf_json(Path::new("x.json"), "{").is_err());
    }
}
