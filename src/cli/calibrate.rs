//! `tprf calibrate tmf8820 CAPTURE_DIR -o OUT_DIR`: the plane sweep through render + sensor, the
//! unit's timing and response fitted once across it, every record scored; writes scores.csv,
//! scores.svg, summary.json and report.json (the `compare` report's data).

use anyhow::{Context, Result, bail};
use clap::Args;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use tprf::calibrate::dataset;
use tprf::calibrate::report::{
    compare_report, global_parameters, plot_svg, summary_figures, table, write_csv,
};
use tprf::calibrate::sweep::{
    CalibrationSettings, Judged, RenderPlan, calibrate_sweep, tmf8820_start,
};
use tprf::compare::report::{HeadlineFigure, ReportProvenance};
use tprf::sensor::{Readout, load_sensor};

#[derive(Args)]
pub struct CalibrateArgs {
    /// The sensor to calibrate (only `tmf8820` so far).
    sensor: String,
    /// Folder with distance_data.json and zone_spec.json.
    capture: PathBuf,
    /// Output folder for scores.csv, scores.svg, summary.json and report.json.
    #[arg(short, long)]
    output: PathBuf,
    /// The scene template: its eye and light are moved to each record's distance.
    #[arg(long, default_value = "scenes/tmf8820-plane.json")]
    scene: PathBuf,
    /// Records fitted and scored: nearest and farthest plane distance, metres.
    #[arg(long, default_value_t = 0.10)]
    min_m: f64,
    #[arg(long, default_value_t = 0.40)]
    max_m: f64,
    /// Path-tracer samples per zone and record.
    #[arg(long, default_value_t = 16384)]
    samples: u64,
    /// Starting laser cycles per frame of the fitted first-photon pile-up.
    #[arg(long, default_value_t = 4e6)]
    cycles: f64,
    /// Leave pile-up out of the model.
    #[arg(long)]
    no_pile_up: bool,
    /// Leave the per-zone time scales out (every zone's arrivals as simulated).
    #[arg(long)]
    no_zone_scales: bool,
    /// Each record's own reference histogram as the response instead of the fitted pulse.
    #[arg(long)]
    reference_response: bool,
}

fn sha256_of(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

fn figures_json(figures: &[HeadlineFigure]) -> serde_json::Value {
    figures
        .iter()
        .map(|f| (f.label.clone(), serde_json::json!(f.value)))
        .collect::<serde_json::Map<_, _>>()
        .into()
}

fn judged_json(judged: &Judged, split: &str) -> serde_json::Value {
    let g = &judged.fit.globals;
    serde_json::json!({
        "split": split,
        "fitted_records": judged.fit.records,
        "scored_records": judged.scores.len(),
        "bin_width_s": g.bin_width_s,
        "scores": figures_json(&summary_figures(&judged.scores)),
    })
}

/// Every output through the one atomic writer: whole or not at all, never through a link.
fn write(path: &Path, text: &str) -> Result<()> {
    Ok(tprf::files::write_atomically(path, text.as_bytes())?)
}

pub fn run(args: CalibrateArgs) -> Result<()> {
    if args.sensor != "tmf8820" {
        bail!("`{}`: only `tmf8820` can be calibrated so far", args.sensor);
    }
    if !(args.min_m < args.max_m) || !(args.cycles > 0.0) || args.samples == 0 {
        bail!("need --min-m below --max-m, positive --cycles and --samples");
    }
    let sweep = dataset::load(&args.capture)?;
    let text = tprf::scene::read_text(&args.scene).context("the scene template")?;
    let preset = load_sensor("tmf8820")?.sensor;
    let Readout::Histogram {
        bin_width_s,
        zero_offset_bins,
        ..
    } = &preset.readout
    else {
        bail!("the tmf8820 preset is not a histogram sensor");
    };
    let reference = args.reference_response;
    let settings = CalibrationSettings {
        min_m: args.min_m,
        max_m: args.max_m,
        plan: RenderPlan {
            samples: args.samples,
            ..Default::default()
        },
        start: tmf8820_start(
            *bin_width_s,
            zero_offset_bins,
            (!args.no_pile_up).then_some(args.cycles),
            !args.no_zone_scales,
            reference,
        ),
    };
    eprintln!(
        "rendering {} records ({} samples per zone), fitting the unit's timing on {} to {} m",
        sweep.records.len(),
        args.samples,
        args.min_m,
        args.max_m
    );
    let outcome = calibrate_sweep(&sweep, (&args.scene, &text), &settings)?;
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create the output folder", args.output.display()))?;

    let records: Vec<_> = outcome.rendered.iter().map(|r| &r.record).collect();
    let mut rows = table(&outcome.near, &records);
    rows.extend(table(&outcome.in_sample.scores, &records));
    let csv_path = args.output.join("scores.csv");
    let mut file = tprf::files::AtomicFile::create(&csv_path)?;
    write_csv(&rows, &mut file).with_context(|| format!("{}: writing", csv_path.display()))?;
    file.commit()?;
    write(
        &args.output.join("scores.svg"),
        &plot_svg(
            &rows,
            "TMF8820 plane sweep: rendered plane through the sensor model against the measurement",
        )?,
    )?;

    let fit = &outcome.in_sample.fit;
    let globals: serde_json::Value = global_parameters(fit)
        .iter()
        .map(|p| {
            (
                p.name.clone(),
                serde_json::json!({ "value": p.value, "std_error": p.std_error, "unit": p.unit }),
            )
        })
        .collect::<serde_json::Map<_, _>>()
        .into();
    let summary = serde_json::json!({
        "model": {
            "render": format!("path tracer, {} samples per zone, seed = record index, one bounce, paths binned at {} mm", args.samples, settings.plan.path_bin_m * 1e3),
            "response": if reference { "each record's reference_hist" } else { "fitted pulse: Gaussian x (two exponentials)" },
            "pile_up": !args.no_pile_up,
            "zone_time_scales": !args.no_zone_scales,
            "per_record": "gain and floor per zone",
            "return": format!("Pearson r over the bins where the fitted signal is >= {}% of its peak", settings.start.return_fraction * 100.0),
        },
        "global_fit": {
            "fitted_on_m": [args.min_m, args.max_m],
            "bin_width_s": fit.globals.bin_width_s,
            "zero_offset_bins": fit.globals.offsets_bins,
            "zone_time_scales": fit.globals.time_scales,
            "cycles": fit.globals.cycles,
            "parameters": globals,
            "deviance_per_dof": fit.deviance / fit.dof.max(1) as f64,
            "iterations": fit.iterations,
            "warnings": fit.warnings,
        },
        "calibration_range": figures_json(&summary_figures(&outcome.in_sample.scores)),
        "held_out_alternate": judged_json(&outcome.alternate, "records sorted by distance: ranks 0, 2, 4, ... fit, ranks 1, 3, 5, ... scored"),
        "held_out_far": judged_json(&outcome.far, &format!("records at {} to {} m fit, those beyond scored", args.min_m, outcome.far_split_m)),
        "below_range": { "records": outcome.near.len(), "scores": figures_json(&summary_figures(&outcome.near)),
                         "note": "scored under the globals fitted on the range, not fitted themselves" },
        "render_noise_over_poisson_sd": { "records_rendered_twice": outcome.render_noise.records,
            "rms_over_the_return": outcome.render_noise.rms, "max_over_the_return": outcome.render_noise.max },
        "scores_csv": "scores.csv (distance_m, zone, peaks in bins from the histogram start, errors in bins, r)",
    });
    let summary_text = serde_json::to_string_pretty(&summary)? + "\n";
    write(&args.output.join("summary.json"), &summary_text)?;

    let provenance = ReportProvenance {
        capture_path: args.capture.display().to_string(),
        capture_sha256: sha256_of(&args.capture.join("distance_data.json"))?,
        capture_kind: "histogram".into(),
        scene_path: args.scene.display().to_string(),
        scene_sha256: sha256_of(&args.scene)?,
        sensor: "tmf8820".into(),
        method: "path".into(),
        effort: format!(
            "{} samples per zone, seed = record index, one bounce",
            args.samples
        ),
        render_error: format!(
            "render noise over the counts' Poisson sd in the return, from second renders of {} records: rms {:.3}, max {:.3}",
            outcome.render_noise.records, outcome.render_noise.rms, outcome.render_noise.max
        ),
        left_out: "bounces past the first (the plane alone cannot return them)".into(),
        noise_model: "Poisson deviance".into(),
        // Timing and the creation time would make the committed report change on every run.
        render_seconds: 0.0,
        compare_seconds: 0.0,
        created_utc: String::new(),
    };
    let report = compare_report(&outcome, provenance, &[0.10, 0.25, 0.40]);
    write(
        &args.output.join("report.json"),
        &(serde_json::to_string_pretty(&report)? + "\n"),
    )?;
    write(
        &args.output.join("report.html"),
        &tprf::report::html::report_html(&report),
    )?;
    println!("{summary_text}");
    eprintln!(
        "render {:.2} s, global fit {:.2} s (wall)",
        outcome.render_seconds, outcome.fit_seconds
    );
    Ok(())
}
