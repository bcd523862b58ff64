//! `tprf render SCENE`: run a solver and write the TPRF as CSV, JSON, `.npy` or `.npz`, or
//! summarise it.

use super::preflight;
use super::shared_args::{CellsArgs, MemoryArgs, ThreadArgs, ToleranceArgs};
use super::summary::{describe_result, describe_scene};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tprf::output::{Provenance, to_json, write_csv, write_npy, write_npz};
use tprf::render::path_sampler::Sampler;
use tprf::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};
use tprf::scene::Scene;

#[derive(Clone, Copy, ValueEnum)]
pub(super) enum MethodArg {
    /// Time-resolved Monte Carlo path tracing.
    Path,
    /// The seed's deterministic procedure on tessellated patches (Lambertian scenes).
    Cells,
}

#[derive(Clone, Copy, ValueEnum)]
pub(super) enum SamplerArg {
    /// Stratified: randomised (Owen-scrambled, shuffled) Sobol points within batches.
    Sobol,
    /// Independent samples: plain Monte Carlo.
    Independent,
}

#[derive(Args)]
pub struct RenderArgs {
    /// Scene file (JSON).
    scene: PathBuf,
    /// Output file; the format follows the extension: .csv, .json, .npy (H x W x T total) or
    /// .npz (total, layers, standard error, time axis, layer names and units, for numpy).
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
    /// Path tracer: `sobol` stratifies each pixel's samples in batches (randomised Sobol points
    /// for the eye's direction and the first bounces; the variance from the spread of the
    /// batches); `independent` draws every number independently (plain Monte Carlo).
    #[arg(long, value_enum, default_value = "sobol")]
    sampler: SamplerArg,
    #[command(flatten)]
    threads: ThreadArgs,
    /// Bounce layers reported separately; more-scattered light goes to the `beyond` layer.
    /// With --method cells, bounces past K are not computed: the result's bound covers them.
    #[arg(long)]
    max_bounces: Option<usize>,
    #[command(flatten)]
    memory: MemoryArgs,
    #[command(flatten)]
    cells: CellsArgs,
    #[command(flatten)]
    tolerance: ToleranceArgs,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Also run the result through this sensor (preset name or file) and write the measurement.
    #[arg(long)]
    sensor: Option<String>,
    /// Where the sensor's measurement goes (CSV plus a `.sensor.json` sidecar).
    #[arg(long, default_value = "measurement.csv", requires = "sensor")]
    measurement: PathBuf,
    /// Start a path render even when a short probe estimates it to take more than an hour.
    #[arg(long)]
    yes: bool,
    /// Render only shard K of N (0-based) of the eye's pixels into a partial JSON result, for
    /// `tprf merge` (path tracer). In a Slurm array job the shard comes from
    /// SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT when this is not given.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
}

/// Above this many paths, a path render first times a probe to estimate how long it will take.
const PROBE_ABOVE_PATHS: u64 = 1_000_000_000;
/// Paths the probe traces (at least one per pixel).
const PROBE_PATHS: u64 = 1 << 16;
/// A render estimated to take longer than this needs `--yes`.
const ASK_ABOVE_SECONDS: f64 = 3600.0;

enum Format {
    Csv,
    Json,
    Npy,
    Npz,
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
        Some("npz") => Ok(Format::Npz),
        _ => bail!(
            "{}: unknown output format; use a name ending in .csv, .json, .npy or .npz",
            path.display()
        ),
    }
}

pub fn run(args: RenderArgs) -> Result<()> {
    let format = args.output.as_deref().map(format_of).transpose()?;
    // Everything that would fail after a long render is checked first: the outputs can be
    // written, the sensor file loads and can read the scene's eye.
    if let Some(path) = &args.output {
        preflight::writable(path, "-o")?;
    }
    let sensor = args
        .sensor
        .as_deref()
        .map(|s| super::sense::load(s, None, None))
        .transpose()?;
    if sensor.is_some() && args.measurement != Path::new("-") {
        preflight::writable(&args.measurement, "--measurement")?;
        preflight::writable(
            &args.measurement.with_extension("sensor.json"),
            "--measurement's sidecar",
        )?;
    }
    let shard = super::shard::from_args_or_slurm(args.shard.as_deref())?;
    if let Some(s) = shard {
        let what = format!("shard {}/{}", s.index, s.count);
        if !matches!(args.method, MethodArg::Path) {
            bail!(
                "{what}: only the path tracer's renders split into shards (each pixel is its own); the cells solver's bounces couple every pixel"
            );
        }
        if !matches!(format, Some(Format::Json)) {
            bail!("{what}: a shard is written as JSON for `tprf merge`: give -o PART.json");
        }
        if sensor.is_some() {
            bail!("{what}: run --sensor on the merged result (`tprf sense`), not on a shard");
        }
    }
    let memory_limit = args.memory.bytes();
    let scene = tprf::scene::load_with_limit(&args.scene, memory_limit)?;
    let pixel_range = shard.map(|s| s.pixels(scene.eye.layout.count()));
    let settings = RenderSettings {
        samples: args.samples.unwrap_or(scene.defaults.samples),
        seed: args.seed.unwrap_or(scene.defaults.seed),
        max_bounces: args.max_bounces.unwrap_or(scene.defaults.max_bounces),
        max_depth: DEFAULT_MAX_DEPTH,
        cell_size_m: args.cells.cell_size,
        eye_grid: args.cells.eye_grid,
        tolerance: args.tolerance.tol,
        memory_limit_bytes: memory_limit,
        // Asked for on the command line, the cells solver stops there; the scene file's default
        // only sets the layers (as for the path tracer), or every cells render would stop at 8.
        last_bounce: args.max_bounces,
        pixel_range,
        sampler: match args.sampler {
            SamplerArg::Sobol => Sampler::Sobol,
            SamplerArg::Independent => Sampler::Independent,
        },
    };
    tprf::scene::check_memory(&scene, &args.scene, settings.max_bounces, memory_limit)?;
    if let Some(loaded) = &sensor {
        preflight::sensor_fits_eye(
            loaded,
            scene.eye.layout.count(),
            scene.eye.layout.kind,
            &format!("the eye of {}", args.scene.display()),
        )?;
    }
    let method = match args.method {
        MethodArg::Path => Method::Path,
        MethodArg::Cells => Method::Cells,
    };
    let pool = args.threads.pool()?;
    if method == Method::Path && !args.yes {
        refuse_if_too_long(&scene, &args.scene, &settings, &pool)?;
    }
    let plan = describe_scene(
        &scene,
        &args.scene,
        settings.max_bounces,
        settings.samples,
        method == Method::Cells,
    );
    if !args.json {
        eprint!("{}", plan.text);
    }
    // Open the output before rendering, under a temporary name renamed into place once it is
    // complete: a bad path fails at once, and a failed write never leaves a file that looks whole.
    let output = args
        .output
        .as_deref()
        .map(tprf::files::AtomicFile::create)
        .transpose()?;

    let total_samples = settings
        .samples
        .saturating_mul(scene.eye.layout.count() as u64);
    // The path tracer counts its samples; the cells method says each phase and bounce as it
    // ends (its work per phase is not known ahead, so it has no bar to fill).
    let bar = match method {
        Method::Path => {
            let bar = ProgressBar::new(total_samples);
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} paths, eta {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar
        }
        Method::Cells => {
            let bar = ProgressBar::new_spinner();
            bar.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] cells: {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            bar.set_message("tessellating");
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
            bar
        }
    };
    let phase_started = Instant::now();
    let unit = scene.eye.response.quantity().unit();
    // When the last bounce ended, for the time one bounce takes.
    let last_bounce = std::sync::Mutex::new((Instant::now(), 0usize));
    let phases = |report: tprf::render::PhaseReport| {
        let line = match report {
            tprf::render::PhaseReport::Phase { name, seconds } => {
                format!("{name} done in {seconds:.2} s")
            }
            tprf::render::PhaseReport::Bounce { k, left } => {
                let mut last = last_bounce.lock().unwrap_or_else(|e| e.into_inner());
                let now = Instant::now();
                // Bounces 3 and up cost about the same; bounces 1 and 2 include their own work.
                let per_bounce = (last.1 >= 2).then(|| (now - last.0).as_secs_f64());
                *last = (now, k);
                describe_bounce(k, &left, unit, per_bounce)
            }
        };
        // A line per phase on standard error, so a log shows where a long run is; the
        // spinner (on a terminal) shows the latest.
        bar.suspend(|| {
            eprintln!(
                "cells [{:.1} s]: {line}",
                phase_started.elapsed().as_secs_f64()
            )
        });
        bar.set_message(line);
    };
    let started = Instant::now();
    let (tprf, stats) = pool.install(|| {
        tprf::render::render_reporting(&scene, method, &settings, &|n| bar.inc(n), &phases)
    })?;
    let wall = started.elapsed().as_secs_f64();
    bar.finish_and_clear();

    if let (Some(path), Some(format), Some(file)) = (&args.output, format, output) {
        let mut w = file;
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
            Format::Json => {
                let mut doc = to_json(&tprf, &provenance);
                if let (Some(s), Some((first, end))) = (shard, pixel_range) {
                    doc["shard"] = serde_json::json!({
                        "index": s.index, "count": s.count, "pixels": [first, end],
                    });
                }
                serde_json::to_writer(&mut w, &doc)
                    .with_context(|| format!("{}: writing JSON", path.display()))?
            }
            Format::Npy => write_npy(&tprf, &mut w)
                .with_context(|| format!("{}: writing .npy", path.display()))?,
            Format::Npz => write_npz(&tprf, &mut w)
                .with_context(|| format!("{}: writing .npz", path.display()))?,
        }
        w.commit()?;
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

/// Refuse a path render estimated, from a short timed probe on the same workers, to take longer
/// than [`ASK_ABOVE_SECONDS`], with the estimate; renders below [`PROBE_ABOVE_PATHS`] start at once.
fn refuse_if_too_long(
    scene: &Scene,
    file: &Path,
    settings: &RenderSettings,
    pool: &rayon::ThreadPool,
) -> Result<()> {
    let pixels = scene.eye.layout.count() as u64;
    let paths = settings.samples.saturating_mul(pixels);
    if paths <= PROBE_ABOVE_PATHS {
        return Ok(());
    }
    let probe = RenderSettings {
        samples: (PROBE_PATHS / pixels.max(1)).max(1),
        ..*settings
    };
    let probe_paths = probe.samples * pixels;
    let started = Instant::now();
    pool.install(|| render(scene, Method::Path, &probe, &|_| {}))?;
    let rate = probe_paths as f64 / started.elapsed().as_secs_f64().max(1e-9);
    let estimate_s = paths as f64 / rate;
    let estimate = format!(
        "{paths:.3e} paths ({} per pixel x {pixels} {}{}) take about {} at the {rate:.3e} paths/s a {probe_paths}-path probe just ran",
        settings.samples,
        scene.eye.layout.kind,
        if pixels == 1 { "" } else { "s" },
        human_duration(estimate_s)
    );
    if estimate_s > ASK_ABOVE_SECONDS {
        bail!(
            "{}: {estimate}; pass --yes to start it anyway, or lower --samples",
            file.display()
        );
    }
    eprintln!("estimate   {estimate}");
    Ok(())
}

/// A progress line of the cells series after bounce `k`: what the rest can add (in `unit`),
/// what the stop waits for, and about how many bounces (and, from `per_bounce` seconds, how long)
/// are left.
fn describe_bounce(
    k: usize,
    left: &tprf::render::BounceOutlook,
    unit: &str,
    per_bounce: Option<f64>,
) -> String {
    let rest = if left.bound.is_finite() {
        format!(
            "the rest adds at most {:.3e} {unit}, the stop waits for {:.3e} {unit}",
            left.bound, left.target
        )
    } else {
        "no bound on the rest yet".to_string()
    };
    let to_go = match (left.bounces_left, per_bounce) {
        (Some(0), _) => "; the series stops here".to_string(),
        (Some(n), Some(s)) => format!("; about {n} more bounce(s), ~{:.1} s", n as f64 * s),
        (Some(n), None) => format!("; about {n} more bounce(s)"),
        (None, _) => String::new(),
    };
    format!("bounce {k} seen by the eye; {rest}{to_go}")
}

/// A duration in the largest unit that keeps it readable: `45 s`, `12.0 min`, `3.2 h`, `41 days`.
fn human_duration(seconds: f64) -> String {
    const UNITS: [(f64, &str); 4] = [
        (365.25 * 86400.0, "years"),
        (86400.0, "days"),
        (3600.0, "h"),
        (60.0, "min"),
    ];
    for (size, name) in UNITS {
        if seconds >= 2.0 * size {
            return format!("{:.1} {name}", seconds / size);
        }
    }
    format!("{seconds:.0} s")
}
