//! `tprf convergence SCENE --reference (analytic|FILE)`: error against run time. Renders with each
//! method at increasing effort, measures every render against the reference, and writes the
//! table (`OUT_PREFIX.csv`) and a log-log plot of error against wall time (`OUT_PREFIX.svg`).

use super::preflight;
use super::shared_args::{MemoryArgs, ThreadArgs, ToleranceArgs};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tprf::output::{Provenance, to_json};
use tprf::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};
use tprf::report::{
    ConvergenceRow, REPORTED_BOUNCES, Reference, Series, convergence_csv_row, convergence_header,
    error_time_svg, measure, measure_image_sum, plane_reference, time_to_error,
};
use tprf::scene::Scene;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// Time-resolved Monte Carlo path tracing; effort is samples per pixel.
    Path,
    /// The deterministic patch solver; effort is the cell size (the eye grid grows with it).
    Cells,
}

/// What the errors are measured over.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MeasureArg {
    /// Every pixel's every bin (the default).
    Pixels,
    /// The whole image's time profile: the pixels summed bin by bin, in the run and in the
    /// reference (whose per-pixel noise the sum averages away).
    ImageSum,
}

#[derive(Args)]
pub struct ConvergenceArgs {
    /// Scene file (JSON).
    scene: PathBuf,
    /// What to measure against: `analytic` (the closed form; the plane case only) or a JSON file
    /// written by `tprf render SCENE --samples N -o FILE.json`.
    #[arg(
        long,
        value_name = "analytic|FILE",
        required_unless_present = "write_reference",
        conflicts_with = "write_reference"
    )]
    reference: Option<String>,
    /// Render a path reference first (--reference-samples per pixel, the scene's seed), write it
    /// to this JSON file and measure against it.
    #[arg(long, value_name = "FILE.json")]
    write_reference: Option<PathBuf>,
    /// Samples per pixel of the reference --write-reference renders.
    #[arg(long, default_value_t = 16_000_000, requires = "write_reference")]
    reference_samples: u64,
    /// Methods to run, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "path,cells")]
    methods: Vec<MethodArg>,
    /// Writes OUT_PREFIX.csv and OUT_PREFIX.svg (default: the scene's name with -convergence).
    #[arg(short, long, value_name = "OUT_PREFIX")]
    output: Option<PathBuf>,
    /// Path method: samples per pixel of the first run.
    #[arg(long, default_value_t = 1024)]
    min_samples: u64,
    /// Path method: samples per pixel of the last run at most.
    #[arg(long, default_value_t = 4_194_304)]
    max_samples: u64,
    /// Path method: factor between the sample counts of successive runs.
    #[arg(long, default_value_t = 4)]
    sample_factor: u64,
    /// Cells method: cell size of the first run, metres; it halves from run to run.
    #[arg(long, default_value_t = 0.5)]
    cell_size_start: f64,
    /// Cells method: smallest cell size run, metres (small cells are slow: this bounds the time).
    #[arg(long, default_value_t = 0.0625)]
    cell_size_min: f64,
    /// Cells method: eye grid of the first run; it doubles as the cell size halves.
    #[arg(long, default_value_t = 16)]
    eye_grid_start: usize,
    #[command(flatten)]
    tolerance: ToleranceArgs,
    /// Seed of the path runs (default: the scene's, or the reference's plus one for a path
    /// reference, so the runs do not reuse the reference's samples).
    #[arg(long)]
    seed: Option<u64>,
    #[command(flatten)]
    threads: ThreadArgs,
    /// Bounce layers rendered separately (default: the scene's, at least 4 for the per-bounce errors).
    #[arg(long)]
    max_bounces: Option<usize>,
    #[command(flatten)]
    memory: MemoryArgs,
    /// Measure errors over every pixel and bin, or over the image's summed time profile.
    #[arg(long, value_enum, default_value = "pixels")]
    measure: MeasureArg,
}

/// One render to do: the method, its settings and how its effort is written in the table.
struct Run {
    method: Method,
    settings: RenderSettings,
    effort: f64,
    effort_unit: &'static str,
}

/// Relative L1 errors whose time to reach is printed for each method.
const TIME_TO_ERROR_TARGETS: [f64; 2] = [1e-2, 1e-3];

pub fn run(args: ConvergenceArgs) -> Result<()> {
    let memory_limit = args.memory.bytes();
    let scene = tprf::scene::load_with_limit(&args.scene, memory_limit)?;
    let max_bounces = args
        .max_bounces
        .unwrap_or(scene.defaults.max_bounces.max(REPORTED_BOUNCES));
    tprf::scene::check_memory(&scene, &args.scene, max_bounces, memory_limit)?;
    let prefix = match &args.output {
        Some(p) => p.clone(),
        None => PathBuf::from(format!(
            "{}-convergence",
            args.scene
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scene".to_string())
        )),
    };
    let (csv_path, svg_path) = (with_suffix(&prefix, "csv"), with_suffix(&prefix, "svg"));
    let mut methods: Vec<MethodArg> = Vec::new();
    for m in &args.methods {
        if !methods.contains(m) {
            methods.push(*m);
        }
    }
    if methods.is_empty() {
        bail!("--methods: name at least one of path, cells");
    }
    let pool = args.threads.pool()?;

    let base = RenderSettings {
        samples: 1,
        seed: scene.defaults.seed,
        max_bounces,
        max_depth: DEFAULT_MAX_DEPTH,
        tolerance: args.tolerance.tol,
        ..RenderSettings::default()
    };
    // Check the efforts and the outputs before a reference render that may take minutes.
    let mut runs = plan(&args, &methods, base)?;
    preflight::writable(&csv_path, "-o")?;
    preflight::writable(&svg_path, "-o")?;
    if let Some(path) = &args.write_reference {
        preflight::writable(path, "--write-reference")?;
    }
    let (reference, reference_name) = load_reference(&args, &scene, &base, &pool)?;
    let reference = match args.measure {
        MeasureArg::Pixels => reference,
        MeasureArg::ImageSum => reference.summed_over_pixels(scene.eye.axis.count),
    };
    let seed = run_seed(&args, &scene, &reference, &methods)?;
    for r in &mut runs {
        r.settings.seed = seed;
    }
    eprintln!("reference  {reference_name}: {}", reference.description);
    for w in &reference.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(noise) = reference.noise_rel_l1 {
        eprintln!(
            "           its own expected relative L1 error is {noise:.2e} (from its standard \
             errors): errors near it measure the reference, not the run"
        );
    }
    eprintln!(
        "runs       {}{}",
        runs.len(),
        if methods.contains(&MethodArg::Path) {
            format!(", path runs with seed {seed}")
        } else {
            String::new()
        }
    );

    // Each row is written as its render finishes: the whole table so far, through the one
    // atomic writer, so an interrupted study keeps every row done and the file is never half a
    // row (the table is small; rewriting it is nothing beside a render).
    let mut table = convergence_header() + "\n";
    let mut write_table = |text: &str| {
        table.push_str(text);
        tprf::files::write_atomically(&csv_path, table.as_bytes()).context("cannot write the table")
    };
    write_table("")?;
    let mut rows = Vec::with_capacity(runs.len());
    for r in &runs {
        let (tprf, wall) = pool.install(|| {
            let started = Instant::now();
            let result = render(&scene, r.method, &r.settings, &|_| {});
            (result, started.elapsed().as_secs_f64())
        });
        let (tprf, _) = tprf.with_context(|| {
            format!(
                "{}: {} at {} {} (leave the method out with --methods)",
                args.scene.display(),
                r.method.name(),
                r.effort,
                r.effort_unit
            )
        })?;
        let errors = match args.measure {
            MeasureArg::Pixels => measure(&tprf, &reference),
            MeasureArg::ImageSum => measure_image_sum(&tprf, &reference),
        };
        eprintln!(
            "{:<6} {:>10} {:<18} {:>9.4} s   rel L1 {:.3e}   rel L2 {:.3e}",
            r.method.name(),
            r.effort,
            r.effort_unit,
            wall,
            errors.rel_l1,
            errors.rel_l2
        );
        let row = ConvergenceRow {
            method: r.method.name().to_string(),
            effort: r.effort,
            effort_unit: r.effort_unit.to_string(),
            wall_s: wall,
            errors,
        };
        write_table(&convergence_csv_row(&row))?;
        rows.push(row);
    }
    let series: Vec<Series> = methods
        .iter()
        .map(|m| {
            let name = match m {
                MethodArg::Path => "path",
                MethodArg::Cells => "cells",
            };
            Series {
                name: name.to_string(),
                points: rows
                    .iter()
                    .filter(|r| r.method == name)
                    .map(|r| (r.wall_s, r.errors.rel_l1))
                    .collect(),
            }
        })
        .collect();
    let scene_name = args
        .scene
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = format!("{scene_name}: relative L1 error against run time");
    let subtitle = format!("reference: {reference_name}, {}", reference.description);
    let svg = error_time_svg(
        &title,
        &subtitle,
        &series,
        reference.noise_rel_l1,
        (1000, 640),
    )?;
    tprf::files::write_atomically(&svg_path, svg.as_bytes()).context("cannot write the plot")?;
    let mut out = super::stdout::stdout();
    // The figure BENCHMARKS.md asks for: how long each method takes to reach 1% and 0.1%.
    for target in TIME_TO_ERROR_TARGETS {
        for s in &series {
            if let Some(t) = time_to_error(&s.points, target) {
                writeln!(
                    out,
                    "time to {:<5} {:<6} {t}",
                    format!("{}%", target * 100.0),
                    s.name
                )?;
            }
        }
    }
    writeln!(out, "written    {}", csv_path.display())?;
    writeln!(out, "written    {}", svg_path.display())?;
    Ok(())
}

/// The reference and a short name for it: the closed form, a file, or a path render made now.
fn load_reference(
    args: &ConvergenceArgs,
    scene: &Scene,
    base: &RenderSettings,
    pool: &rayon::ThreadPool,
) -> Result<(Reference, String)> {
    if let Some(path) = &args.write_reference {
        let settings = RenderSettings {
            samples: args.reference_samples,
            ..*base
        };
        eprintln!(
            "rendering the reference: path, {} samples per pixel, seed {} ...",
            settings.samples, settings.seed
        );
        let (result, wall) = pool.install(|| {
            let started = Instant::now();
            let result = render(scene, Method::Path, &settings, &|_| {});
            (result, started.elapsed().as_secs_f64())
        });
        let (tprf, stats) = result.context("rendering the reference")?;
        let provenance = Provenance {
            scene_file: args.scene.display().to_string(),
            scene_sha256: scene.sha256.clone(),
            description: scene.description.clone(),
            method: Method::Path.name().to_string(),
            seed: settings.seed,
            wall_seconds: wall,
            stats,
        };
        let mut w = tprf::files::AtomicFile::create(path)?;
        serde_json::to_writer(&mut w, &to_json(&tprf, &provenance))
            .with_context(|| format!("{}: writing the reference", path.display()))?;
        w.commit()?;
        eprintln!("reference  written to {} in {wall:.2} s", path.display());
        let reference = Reference::from_tprf(
            &tprf,
            format!("path render, {} samples per pixel", settings.samples),
            Method::Path.name(),
            settings.seed,
        );
        return Ok((reference, file_name(path)));
    }
    let given = args.reference.as_deref().unwrap_or("analytic");
    if given == "analytic" {
        let reference = plane_reference(scene)
            .with_context(|| format!("{}: --reference analytic", args.scene.display()))?;
        return Ok((reference, "analytic".to_string()));
    }
    let path = Path::new(given);
    // A regular file only, bounded as a rendered TPRF is.
    let reference_file = tprf::json_file::JsonKind {
        what: "reference file",
        max_bytes: 1 << 30,
    };
    let text = tprf::json_file::read_text(path, &reference_file)?;
    let reference = Reference::from_json(&text, &path.display().to_string(), scene)
        .with_context(|| format!("{}: not usable as the reference", path.display()))?;
    Ok((reference, file_name(path)))
}

/// The path runs' seed: the user's, else one that differs from a path reference's (a run with the
/// reference's seed would reuse the reference's own samples and look more accurate than it is).
fn run_seed(
    args: &ConvergenceArgs,
    scene: &Scene,
    reference: &Reference,
    methods: &[MethodArg],
) -> Result<u64> {
    let reference_path_seed = match (&reference.method, reference.seed) {
        (Some(m), Some(s)) if m == "path" => Some(s),
        _ => None,
    };
    match (args.seed, reference_path_seed) {
        (Some(seed), Some(r)) if seed == r && methods.contains(&MethodArg::Path) => bail!(
            "--seed {seed} is the seed the path reference was rendered with: the runs would reuse \
             its samples and their errors would look smaller than they are; pass another --seed"
        ),
        (Some(seed), _) => Ok(seed),
        (None, Some(r)) => Ok(r.wrapping_add(1)),
        (None, None) => Ok(scene.defaults.seed),
    }
}

/// Every render, in order: each method from the smallest effort to the largest.
fn plan(args: &ConvergenceArgs, methods: &[MethodArg], base: RenderSettings) -> Result<Vec<Run>> {
    let mut runs = Vec::new();
    for method in methods {
        match method {
            MethodArg::Path => {
                if args.min_samples == 0 || args.max_samples < args.min_samples {
                    bail!(
                        "--min-samples must be at least 1 and at most --max-samples (got {} and {})",
                        args.min_samples,
                        args.max_samples
                    );
                }
                if args.sample_factor < 2 {
                    bail!(
                        "--sample-factor must be at least 2 (got {})",
                        args.sample_factor
                    );
                }
                let mut samples = Some(args.min_samples);
                while let Some(s) = samples.filter(|&s| s <= args.max_samples) {
                    runs.push(Run {
                        method: Method::Path,
                        settings: RenderSettings { samples: s, ..base },
                        effort: s as f64,
                        effort_unit: "samples_per_pixel",
                    });
                    samples = s.checked_mul(args.sample_factor);
                }
            }
            MethodArg::Cells => {
                let (start, min) = (args.cell_size_start, args.cell_size_min);
                if !(start > 0.0 && start.is_finite() && min > 0.0 && min <= start) {
                    bail!(
                        "--cell-size-start and --cell-size-min must be positive with min <= start (got {start} and {min})"
                    );
                }
                if args.eye_grid_start == 0 {
                    bail!("--eye-grid-start must be at least 1");
                }
                let (mut size, mut grid) = (start, args.eye_grid_start);
                while size >= min * (1.0 - 1e-9) {
                    runs.push(Run {
                        method: Method::Cells,
                        settings: RenderSettings {
                            cell_size_m: size,
                            eye_grid: grid,
                            ..base
                        },
                        effort: size,
                        effort_unit: "cell_size_m",
                    });
                    size *= 0.5;
                    grid = grid.saturating_mul(2);
                }
            }
        }
    }
    Ok(runs)
}

/// `prefix` with `.ext` appended (not replacing anything after a dot in the prefix).
fn with_suffix(prefix: &Path, ext: &str) -> PathBuf {
    let mut s = prefix.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}
