//! `tprf render SCENE`: run a solver and write the TPRF as CSV, JSON or `.npy`, or summarise it.

use super::summary::{describe_result, describe_scene};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tprf::output::{Provenance, to_json, write_csv, write_npy};
use tprf::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};

#[derive(Clone, Copy, ValueEnum)]
pub(super) enum MethodArg {
    /// Time-resolved Monte Carlo path tracing.
    Path,
    /// The seed's deterministic procedure on tessellated patches (Lambertian scenes).
    Cells,
}

#[derive(Args)]
pub struct RenderArgs {
    /// Scene file (JSON).
    scene: PathBuf,
    /// Output file; the format follows the extension: .csv, .json or .npy (H x W x T total).
    #[arg(short, long)]
    output: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "path")]
    method: MethodArg,
    /// Samples per pixel (default: the scene's, else 4096).
    #[arg(long)]
    samples: Option<u64>,
    /// Random seed; the same seed gives the same bits for any thread count.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: one per core; at most 1024).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    threads: Option<u16>,
    /// Bounce layers reported separately; more-scattered light goes to the `beyond` layer.
    #[arg(long)]
    max_bounces: Option<usize>,
    /// Refuse renders whose result needs more memory than this, MiB.
    #[arg(long, default_value_t = tprf::scene::DEFAULT_MEMORY_LIMIT_BYTES >> 20)]
    memory_limit_mib: u64,
    /// Cells method: longest patch edge, metres.
    #[arg(long, default_value_t = 0.125)]
    cell_size: f64,
    /// Cells method: eye directions per pixel along each side of the pixel.
    #[arg(long, default_value_t = 64)]
    eye_grid: usize,
    /// Cells method: stop when the bound on the remaining bounces is below this fraction of the
    /// result.
    #[arg(long, default_value_t = 1e-4)]
    tol: f64,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Also run the result through this sensor (preset name or file) and write the measurement.
    #[arg(long)]
    sensor: Option<String>,
    /// Where the sensor's measurement goes (CSV plus a `.sensor.json` sidecar).
    #[arg(long, default_value = "measurement.csv", requires = "sensor")]
    measurement: PathBuf,
}

enum Format {
    Csv,
    Json,
    Npy,
}

fn format_of(path: &Path) -> Result<Format> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("csv") => Ok(Format::Csv),
        Some("json") => Ok(Format::Json),
        Some("npy") => Ok(Format::Npy),
        _ => bail!(
            "{}: unknown output format; use a name ending in .csv, .json or .npy",
            path.display()
        ),
    }
}

pub fn run(args: RenderArgs) -> Result<()> {
    let format = args.output.as_deref().map(format_of).transpose()?;
    // Load the sensor first: a bad sensor file fails before a long render, not after.
    let sensor = args
        .sensor
        .as_deref()
        .map(|s| super::sense::load(s, None, None))
        .transpose()?;
    let memory_limit = args.memory_limit_mib.saturating_mul(1 << 20);
    let scene = tprf::scene::load_with_limit(&args.scene, memory_limit)?;
    let settings = RenderSettings {
        samples: args.samples.unwrap_or(scene.defaults.samples),
        seed: args.seed.unwrap_or(scene.defaults.seed),
        max_bounces: args.max_bounces.unwrap_or(scene.defaults.max_bounces),
        max_depth: DEFAULT_MAX_DEPTH,
        cell_size_m: args.cell_size,
        eye_grid: args.eye_grid,
        tolerance: args.tol,
        memory_limit_bytes: memory_limit,
    };
    tprf::scene::check_memory(
        &scene,
        &args.scene,
        settings.max_bounces,
        args.memory_limit_mib.saturating_mul(1 << 20),
    )?;
    let method = match args.method {
        MethodArg::Path => Method::Path,
        MethodArg::Cells => Method::Cells,
    };
    let plan = describe_scene(&scene, &args.scene, settings.max_bounces, settings.samples);
    if !args.json {
        eprint!("{}", plan.text);
    }
    // Open the output before rendering, under a temporary name renamed into place once it is
    // complete: a bad path fails at once, and a failed write never leaves a file that looks whole.
    let partial = match &args.output {
        Some(path) => {
            let mut name = path.as_os_str().to_owned();
            name.push(".partial");
            let partial = PathBuf::from(name);
            let file = std::fs::File::create(&partial)
                .with_context(|| format!("{}: cannot create the output file", path.display()))?;
            Some((partial, file))
        }
        None => None,
    };

    let total_samples = settings
        .samples
        .saturating_mul(scene.eye.layout.count() as u64);
    let bar = ProgressBar::new(total_samples);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} paths, eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.map_or(0, usize::from))
        .build()
        .context("cannot start the worker threads")?;
    let started = Instant::now();
    let (tprf, stats) = pool.install(|| render(&scene, method, &settings, &|n| bar.inc(n)))?;
    let wall = started.elapsed().as_secs_f64();
    bar.finish_and_clear();

    if let (Some(path), Some(format), Some((partial, file))) = (&args.output, format, partial) {
        let mut w = BufWriter::new(file);
        let provenance = Provenance {
            scene_file: args.scene.display().to_string(),
            scene_sha256: scene.sha256.clone(),
            description: scene.description.clone(),
            method: method.name().to_string(),
            seed: settings.seed,
            wall_seconds: wall,
            stats,
        };
        match format {
            Format::Csv => write_csv(&tprf, &mut w)
                .with_context(|| format!("{}: writing CSV", path.display()))?,
            Format::Json => serde_json::to_writer(&mut w, &to_json(&tprf, &provenance))
                .with_context(|| format!("{}: writing JSON", path.display()))?,
            Format::Npy => write_npy(&tprf, &mut w)
                .with_context(|| format!("{}: writing .npy", path.display()))?,
        }
        w.flush()
            .with_context(|| format!("{}: writing", path.display()))?;
        drop(w);
        std::fs::rename(&partial, path).with_context(|| {
            format!(
                "{}: cannot move the finished output into place",
                path.display()
            )
        })?;
    }

    if let Some(loaded) = &sensor {
        let m = loaded.sensor.sense(&tprf)?;
        super::sense::write_outputs(
            &m,
            loaded,
            &args.scene.display().to_string(),
            &args.measurement,
        )?;
    }

    let summary = describe_result(&tprf, wall, &stats);
    let mut out = super::stdout::stdout();
    if args.json {
        let mut doc = summary.json;
        doc["output"] = serde_json::json!(args.output.as_ref().map(|p| p.display().to_string()));
        doc["seed"] = serde_json::json!(settings.seed);
        doc["samples_per_pixel"] = serde_json::json!(settings.samples);
        // The plan's notes (warnings, what is left out) go with the numbers.
        doc["notes"] = plan.json["notes"].clone();
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
    } else {
        write!(out, "{}", summary.text)?;
        if let Some(path) = &args.output {
            writeln!(out, "written    {}", path.display())?;
        }
    }
    Ok(())
}
