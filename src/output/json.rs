//! JSON output: the same numbers as the CSV plus everything needed to reproduce and interpret them.

use super::layer_names;
use crate::render::RenderStats;
use crate::tprf::Tprf;
use serde_json::{Value, json};

/// Where a result came from: written beside the numbers so a file explains itself.
#[derive(Debug, Clone)]
pub struct Provenance {
    pub scene_file: String,
    pub scene_sha256: String,
    pub description: String,
    pub method: String,
    pub seed: u64,
    pub wall_seconds: f64,
    pub stats: RenderStats,
}

/// The whole result as one JSON document. `values_per_pixel` arrays are indexed [pixel][bin].
pub fn to_json(tprf: &Tprf, prov: &Provenance) -> Value {
    let bins = tprf.axis.count;
    let per_pixel = |values: &[f64]| -> Value {
        values
            .chunks(bins)
            .map(|c| c.to_vec())
            .collect::<Vec<_>>()
            .into()
    };
    let std_error: Vec<f64> = tprf.total_error.iter().map(|&e| f64::from(e)).collect();
    let layers: serde_json::Map<String, Value> = layer_names(tprf.max_bounce)
        .into_iter()
        .zip(&tprf.layers)
        .map(|(name, l)| (name, per_pixel(l)))
        .collect();
    let layer_std_error: serde_json::Map<String, Value> = layer_names(tprf.max_bounce)
        .into_iter()
        .zip(&tprf.layer_error)
        .map(|(name, e)| {
            (
                name,
                per_pixel(&e.iter().map(|&x| f64::from(x)).collect::<Vec<_>>()),
            )
        })
        .collect();
    let left = &tprf.left_out;
    json!({
        "tool": "tprf",
        "tool_version": env!("CARGO_PKG_VERSION"),
        "scene": { "file": prov.scene_file, "sha256": prov.scene_sha256, "description": prov.description },
        "method": prov.method,
        "seed": prov.seed,
        "samples_per_pixel": tprf.samples_per_pixel,
        "sampling": tprf.sampling.map(|s| json!({
            "sampler": s.sampler,
            "batch": s.batch,
            "variance": "from the spread of the batch means (batches are independent randomisations)",
        })),
        "max_bounce": tprf.max_bounce,
        "quantity": tprf.quantity.name(),
        "units": {
            "values": format!("{} per bin (integrated over the bin), for the scene's lights as written", tprf.quantity.unit()),
            "time": "s",
            "optical_path": "m",
        },
        "time_axis": {
            "start_s": tprf.axis.start_s(), "width_s": tprf.axis.width_s(), "count": bins,
            "start_m": tprf.axis.start_m, "width_m": tprf.axis.width_m,
        },
        "pixels": { "kind": tprf.pixels.kind, "width": tprf.pixels.width, "height": tprf.pixels.height,
                    "order": "row-major, row 0 at the top" },
        "left_out": {
            "paths_cut_past_window": left.paths_cut_past_window,
            "paths_at_depth_cap": left.paths_at_depth_cap,
            "depth_cap_throughput": left.depth_cap_throughput,
            "energy_bound": left.energy_bound,
            "note": left.note,
        },
        "stats": { "wall_seconds": prov.wall_seconds, "paths": prov.stats.paths, "rays": prov.stats.rays,
                   "shadow_rays": prov.stats.shadow_rays },
        "total": per_pixel(&tprf.total),
        "total_std_error": per_pixel(&std_error),
        "layers": layers,
        "layer_std_error": layer_std_error,
    })
}
