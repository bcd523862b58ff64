//! The whole TMF8820 plane sweep through render + sensor, timed: the 121 records at 0.10-0.40 m
//! rendered by the path tracer (window and one bounce only, as `tprf calibrate tmf8820` renders
//! them) and the unit's parameters fitted once across them (`compare::sweep::fit_sweep`), beside
//! a baseline in the same run: one record's render alone; and the same work through the
//! general path as a whole process, `tprf compare --sweep` on the imported bundle (121 records,
//! each rendered by `render_for_record` over the window its bins can see, one unit fit, no
//! held-out split, nothing scored apart).
//!
//! `cargo bench --bench sweep`: three runs of each, medians printed; written up in BENCHMARKS.md.

use std::path::Path;
use std::time::Instant;
use tprf::calibrate::dataset;
use tprf::calibrate::sweep::{RenderPlan, render_record, tmf8820_start, within};
use tprf::compare::sweep::fit_sweep;
use tprf::sensor::{Readout, load_sensor};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sweep = dataset::load(&root.join("captures/tmf8820-plane-distance")).expect("capture");
    let path = root.join("scenes/tmf8820-plane.json");
    let text = std::fs::read_to_string(&path).expect("scene");
    let preset = load_sensor("tmf8820").expect("preset").sensor;
    let Readout::Histogram {
        bin_width_s,
        zero_offset_bins,
        ..
    } = &preset.readout
    else {
        unreachable!("tmf8820 is a histogram sensor")
    };
    let start = tmf8820_start(*bin_width_s, zero_offset_bins, Some(4e6), true, false);
    let plan = RenderPlan::default();
    let in_range: Vec<(usize, &dataset::Record)> = sweep
        .records
        .iter()
        .enumerate()
        .filter(|(_, r)| r.distance_m >= 0.10 - 1e-9 && r.distance_m <= 0.40 + 1e-9)
        .collect();
    let (mut one, mut whole, mut renders) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3 {
        let t = Instant::now();
        let (i, r) = in_range[in_range.len() / 2];
        render_record(i, r, &sweep.zones, (&path, &text), &plan, i as u64).expect("render");
        one.push(t.elapsed().as_secs_f64());

        let t = Instant::now();
        let rendered: Vec<_> = in_range
            .iter()
            .map(|&(i, r)| {
                render_record(i, r, &sweep.zones, (&path, &text), &plan, i as u64).expect("render")
            })
            .collect();
        renders.push(t.elapsed().as_secs_f64());
        let records = within(&rendered, 0.10, 0.40);
        let fit = fit_sweep(&records, &start).expect("fit");
        whole.push(t.elapsed().as_secs_f64());
        eprintln!(
            "run: one record {:.3} s, 121 renders {:.2} s, renders + fit {:.2} s ({} iterations)",
            one.last().unwrap(),
            renders.last().unwrap(),
            whole.last().unwrap(),
            fit.iterations
        );
    }
    let (one, renders, whole) = (median(one), median(renders), median(whole));
    let process = compare_sweep_process(root);
    println!(
        "median of 3: tprf compare --sweep (121 records, 16384 samples, --held-out none) as a whole process {process:.2} s ({:.2} x the library's renders + fit)",
        process / whole
    );
    println!(
        "median of 3: one record's render {one:.3} s; 121 renders {renders:.2} s; renders + global fit {whole:.2} s ({:.0} x one render)",
        whole / one
    );
}

/// Median of three whole-process runs of `tprf compare --sweep` over the imported plane sweep
/// (imported once, outside the timing), seconds.
fn compare_sweep_process(root: &Path) -> f64 {
    let tprf = env!("CARGO_BIN_EXE_tprf");
    let dir = std::env::temp_dir().join(format!("tprf-bench-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let bundle = dir.join("bundle");
    let status = std::process::Command::new(tprf)
        .args(["import", "tmf8820-json"])
        .arg(root.join("captures/tmf8820-plane-distance/distance_data.json"))
        .arg("-o")
        .arg(&bundle)
        .stdout(std::process::Stdio::null())
        .status()
        .expect("tprf import");
    assert!(status.success(), "tprf import failed");
    let mut sweep: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("scenes/sweeps/tmf8820-plane.json")).expect("sweep"),
    )
    .expect("sweep JSON");
    sweep["template"] = root
        .join("scenes/tmf8820-plane.json")
        .display()
        .to_string()
        .into();
    sweep["capture"] = bundle.display().to_string().into();
    if let Some(map) = sweep.as_object_mut() {
        map.remove("scored_apart");
    }
    let sweep_file = dir.join("sweep.json");
    std::fs::write(&sweep_file, sweep.to_string()).expect("sweep file");
    let mut times = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        let out = std::process::Command::new(tprf)
            .args(["compare", "--sweep"])
            .arg(&sweep_file)
            .args(["--samples", "16384", "--held-out", "none", "-o"])
            .arg(dir.join("report"))
            .output()
            .expect("tprf compare");
        times.push(t.elapsed().as_secs_f64());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("run: tprf compare --sweep {:.2} s", times.last().unwrap());
    }
    let _ = std::fs::remove_dir_all(&dir);
    median(times)
}
