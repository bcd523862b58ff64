//! `tprf convergence` as a user runs it: the plane against its closed form (table, falling error,
//! plot) and the refusal of an analytic reference for a scene no closed form covers.

mod common;

use common::repo_path;
use std::process::Command;

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

const HEADER: &str = "method,effort,effort_unit,wall_s,rel_l1,rel_l2,\
rel_l1_bounce_1,rel_l1_bounce_2,rel_l1_bounce_3,rel_l1_bounce_4";

#[test]
fn plane_against_its_closed_form_writes_a_table_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let prefix = dir.path().join("plane");
    // Path at 1024, 16384 and 262144 samples (each 16x the last); cells at one coarse size.
    let o = tprf()
        .args([
            "convergence",
            repo_path("scenes/plane.json").to_str().unwrap(),
            "--reference",
            "analytic",
            "--methods",
            "path,cells",
            "--min-samples",
            "1024",
            "--max-samples",
            "262144",
            "--sample-factor",
            "16",
            "--cell-size-start",
            "0.5",
            "--cell-size-min",
            "0.5",
            "-o",
        ])
        .arg(&prefix)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let csv = std::fs::read_to_string(dir.path().join("plane.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let efforts: Vec<(&str, &str, &str)> = rows.iter().map(|r| (r[0], r[1], r[2])).collect();
    assert_eq!(
        efforts,
        [
            ("path", "1024", "samples_per_pixel"),
            ("path", "16384", "samples_per_pixel"),
            ("path", "262144", "samples_per_pixel"),
            ("cells", "0.5", "cell_size_m"),
        ]
    );
    for r in &rows {
        assert_eq!(r.len(), HEADER.split(',').count(), "{r:?}");
        let wall: f64 = r[3].parse().unwrap();
        let (l1, l2): (f64, f64) = (r[4].parse().unwrap(), r[5].parse().unwrap());
        assert!(wall >= 0.0 && l1 > 0.0 && l2 > 0.0, "{r:?}");
        // The plane is single scattering: bounce 1 is the total, later bounces have no reference.
        assert_eq!(r[6], r[4], "{r:?}");
        assert_eq!(&r[7..], ["", "", ""], "{r:?}");
    }
    // 256x the samples: the error falls about 16x; a 2x fall is far outside the noise.
    let l1 = |i: usize| rows[i][4].parse::<f64>().unwrap();
    assert!(
        l1(2) < 0.5 * l1(0),
        "path error {} at 1024 samples, {} at 262144",
        l1(0),
        l1(2)
    );

    let svg = std::fs::read_to_string(dir.path().join("plane.svg")).unwrap();
    assert_eq!(xml_root(&svg), "svg", "{svg}");
    // One line per method: the series are the only polylines of their stroke width.
    let series = format!(
        "stroke-width=\"{}\" points=",
        tprf::report::SERIES_STROKE_WIDTH
    );
    assert_eq!(svg.matches(&series).count(), 2, "{svg}");
    for text in ["plane.json", "analytic", "path", "cells", "wall time"] {
        assert!(svg.contains(text), "the plot does not mention {text}");
    }
}

#[test]
fn analytic_reference_is_refused_for_a_scene_without_a_closed_form() {
    let o = tprf()
        .args([
            "convergence",
            repo_path("scenes/corner.json").to_str().unwrap(),
            "--reference",
            "analytic",
            "--methods",
            "path",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        stderr.contains("analytic references exist only for the plane case"),
        "{stderr}"
    );
    assert!(stderr.contains("it has 2 shapes"), "{stderr}");
    assert!(stderr.contains("pass a reference FILE"), "{stderr}");
}

#[test]
fn a_reference_file_for_another_scene_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("plane.json");
    let o = tprf()
        .args([
            "render",
            repo_path("scenes/plane.json").to_str().unwrap(),
            "--samples",
            "64",
            "-o",
        ])
        .arg(&reference)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = tprf()
        .args([
            "convergence",
            repo_path("scenes/corner.json").to_str().unwrap(),
            "--methods",
            "path",
            "--reference",
        ])
        .arg(&reference)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("its time axis (220 bins of 0.01 m from 1.9 m) is not the scene's"),
        "{stderr}"
    );
}

/// The root element's name of a well-formed XML document (declaration and comments allowed);
/// panics on unbalanced or crossed tags, or text outside the root.
fn xml_root(text: &str) -> String {
    let mut stack: Vec<String> = Vec::new();
    let mut root = None;
    let mut rest = text;
    while let Some(open) = rest.find('<') {
        assert!(
            !stack.is_empty() || rest[..open].trim().is_empty(),
            "text outside the root element"
        );
        let close = rest[open..].find('>').expect("unclosed tag") + open;
        let tag = &rest[open + 1..close];
        rest = &rest[close + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(stack.pop().as_deref(), Some(name.trim()), "crossed tags");
            continue;
        }
        let name = tag
            .split(|c: char| c.is_whitespace() || c == '/')
            .next()
            .unwrap()
            .to_string();
        assert!(!name.is_empty(), "empty tag name");
        if stack.is_empty() {
            assert!(root.is_none(), "two root elements");
            root = Some(name.clone());
        }
        if !tag.ends_with('/') {
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed elements {stack:?}");
    assert!(rest.trim().is_empty(), "text after the root element");
    root.expect("no element")
}

#[test]
fn an_output_folder_that_does_not_exist_is_refused_before_the_reference_render() {
    let dir = tempfile::tempdir().unwrap();
    let o = tprf()
        .args([
            "convergence",
            repo_path("scenes/corner.json").to_str().unwrap(),
        ])
        .arg("--write-reference")
        .arg(dir.path().join("ref.json"))
        .arg("-o")
        .arg(dir.path().join("missing").join("corner"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("missing does not exist"), "{stderr}");
    assert!(!stderr.contains("rendering the reference"), "{stderr}");
    assert!(!dir.path().join("ref.json").exists());
}
