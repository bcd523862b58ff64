//! `compare --method auto`: the cells solver renders a record whose scene it can solve, the
//! path tracer one it cannot (a mirror), and what each record was rendered with is what the
//! simulation says; the two methods' renders of the same record agree in total energy within
//! the path tracer's own standard error.

use std::path::{Path, PathBuf};
use tprf::compare::expected::RecordBins;
use tprf::compare::run::{CompareSettings, SceneTemplate, render_for_record};
use tprf::render::Method;
use tprf::scene::template::Override;
use tprf::sensor::Readout;

fn repo_path(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn auto_takes_cells_where_they_apply_and_the_path_tracer_elsewhere() {
    let path = repo_path("scenes/tmf8820-plane.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let template = SceneTemplate {
        path: &path,
        text: &text,
    };
    let sensor = tprf::sensor::load_sensor("tmf8820").unwrap().sensor;
    let Readout::Histogram {
        start_s,
        bin_width_s,
        bins,
        ..
    } = sensor.readout
    else {
        panic!("the preset is a histogram sensor")
    };
    let record = RecordBins {
        start_s,
        width_s: bin_width_s,
        bins,
    };
    let auto = CompareSettings {
        auto_method: true,
        samples: Some(65_536),
        ..CompareSettings::default()
    };
    let cells = render_for_record(template, &[], &sensor, &record, &auto).unwrap();
    assert_eq!(cells.method, Method::Cells);
    let path_settings = CompareSettings {
        auto_method: false,
        ..auto.clone()
    };
    let traced = render_for_record(template, &[], &sensor, &record, &path_settings).unwrap();
    assert_eq!(traced.method, Method::Path);
    // The same window's energy: the path tracer's total against the cells solver's, within 5
    // of the path tracer's standard errors plus the cells solver's stated bound on the bounces
    // it left out and the tolerance its direct pass refines each pixel to (relative L1, so at
    // most that fraction of the total).
    let (a, b) = (cells.tprf.total_sum(), traced.tprf.total_sum());
    let se = traced.tprf.total_sum_variance().sqrt();
    let bound = cells.tprf.left_out.energy_bound.unwrap_or(0.0);
    let refined_to = auto.render.tolerance * a.abs();
    assert!(
        (a - b).abs() < 5.0 * se + bound.abs() + refined_to,
        "cells {a}, path {b} +- {se} (cells' bound {bound}, direct pass refined to {refined_to})"
    );
    // A mirror is beyond the cells solver: auto renders it with the path tracer.
    let mirror = Override {
        pointer: "/materials/table".into(),
        value: serde_json::json!({"type": "mirror", "reflectance": 0.9}),
    };
    let mirrored = render_for_record(template, &[mirror], &sensor, &record, &auto).unwrap();
    assert_eq!(mirrored.method, Method::Path);
}
