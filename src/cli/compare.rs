//! `tprf compare`: a capture beside its simulation. Reads (or, with no `--capture`, records from
//! the built-in mock rig) a capture, renders its scene for each record over only the window the
//! record can see, runs it through the sensor model, fits what the user cannot know (gain,
//! floor, time offset), and writes `report.html` and `report.json` with a short summary.

use super::capture::{Recording, record};
use super::exit::{FailAs, Failure};
use anyhow::{Context, Result, anyhow};
use clap::Args;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tprf::capture::{
    BinWidth, Capture, CaptureData, HistogramCapture, MockRig, Provenance, read_capture,
};
use tprf::compare::nuisance::FitSettings;
use tprf::compare::report::{CompareReport, HeadlineFigure, ReportProvenance};
use tprf::compare::run::{
    CompareSettings, RecordOutcome, SceneTemplate, compare_histogram_record, compare_scope_record,
};
use tprf::device::scope::ScopeSettings;
use tprf::open::ConnectOptions;
use tprf::render::Method;

/// The unknowns the built-in mock rig hides when `tprf compare` records its own capture: a
/// cable delay, an uncalibrated gain and a DC offset, as a real bench has them. The comparison
/// is not told them; the report sets them beside what the fit recovered.
pub const BUILT_IN_RIG: MockRig = MockRig {
    cable_delay_s: 2.7e-9,
    gain: 0.85,
    offset_v: 4e-4,
};

#[derive(Args)]
pub struct CompareArgs {
    /// The capture folder. Without it, a capture is first recorded from `--device` (the built-in
    /// mock rig by default) into OUTPUT/capture.
    #[arg(long)]
    pub(super) capture: Option<PathBuf>,
    /// Where to record when no --capture is given.
    #[arg(long, default_value = "mock::rigol")]
    pub(super) device: String,
    /// The scene the capture was taken of; by default the one a simulated capture records.
    #[arg(long)]
    pub(super) scene: Option<PathBuf>,
    /// The sensor model (preset or file); by default the one the capture records.
    #[arg(long)]
    pub(super) sensor: Option<String>,
    /// The report folder (created if missing; report.json and report.html are replaced).
    #[arg(short, long, default_value = "compare-report")]
    pub(super) output: PathBuf,
    #[arg(long, value_enum, default_value = "path")]
    pub(super) method: CompareMethodArg,
    /// Samples per pixel (path tracer); the scene's own by default.
    #[arg(long)]
    pub(super) samples: Option<u64>,
    #[arg(long)]
    pub(super) seed: Option<u64>,
    /// Largest time offset the fit considers, in record bins either way.
    #[arg(long, default_value_t = 10.0)]
    pub(super) max_offset_bins: f64,
    /// Fine bins per record bin that the simulation is read at.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub(super) per_bin: u64,
    /// Histogram captures: take each record's light envelope from its own optical reference
    /// channel (floor removed, as the preset's mean was made) instead of the preset's.
    #[arg(long)]
    pub(super) envelope_from_reference: bool,
    /// A sweep file: records of one or more captures, each with its scene from a template
    /// (scenes/sweeps/ has examples); or a folder of capture bundles, every record of each
    /// against --scene (or the scene a simulated capture records), at its pose when it has one.
    /// Replaces --capture.
    #[arg(long, conflicts_with = "capture")]
    pub(super) sweep: Option<PathBuf>,
    /// With --sweep: fit every record on its own (gain, floor and offset per record and zone)
    /// instead of the sensor unit once across the sweep. Scope sweeps are always per record.
    #[arg(long, requires = "sweep")]
    pub(super) per_record: bool,
    /// With --sweep: the held-out check of the unit fit. alternate: fit every other record by
    /// the swept parameter, score the rest; far: fit the lower half of its range, score the
    /// upper; none.
    #[arg(long, value_enum, default_value = "alternate")]
    pub(super) held_out: HeldOutArg,
    /// With --sweep: the unit's response. fitted: one pulse shape fitted across the sweep;
    /// reference: each record's own reference channel (the sensor's envelope where a record
    /// has none), nothing fitted.
    #[arg(long, value_enum, default_value = "fitted")]
    pub(super) unit_response: UnitResponseArg,
    /// Print the report as JSON instead of the summary.
    #[arg(long)]
    pub(super) json: bool,
}

/// `--method` of `compare`: a render method, or the choice of one per record's scene.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CompareMethodArg {
    /// Time-resolved Monte Carlo path tracing (the default: at the sensor windows compare
    /// renders, the fastest today).
    Path,
    /// The seed's deterministic procedure on tessellated patches (Lambertian scenes).
    Cells,
    /// The cells solver where it can solve the record's scene (Lambertian surfaces, impulse
    /// emission), the path tracer otherwise; the report names the method each used.
    Auto,
}

/// `--held-out`: which records the unit fit's held-out check fits and scores.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum HeldOutArg {
    None,
    Alternate,
    Far,
}

/// `--unit-response`: the system response of a sweep's unit fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum UnitResponseArg {
    Fitted,
    Reference,
}

pub fn run(args: CompareArgs) -> Result<()> {
    let began = Instant::now();
    if !(args.max_offset_bins.is_finite() && args.max_offset_bins > 0.0) {
        return Err(anyhow!("--max-offset-bins must be a positive number"));
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create the report folder", args.output.display()))?;
    if let Some(sweep) = &args.sweep {
        let report = super::compare_sweep::run(&args, sweep, began)?;
        return write_and_print(&args, &report);
    }
    let capture_dir = match &args.capture {
        Some(dir) => dir.clone(),
        None => record_built_in(&args)?,
    };
    let capture = read_capture(&capture_dir)
        .map_err(anyhow::Error::from)
        .fail_as(Failure::Verification)?;
    let provenance = capture
        .manifest
        .as_scope()
        .and_then(|m| m.simulated.clone());
    let (scene_path, scene_text) = scene_of(&args, provenance.as_ref())?;
    let sensor_name = sensor_of(&args, &capture, &capture_dir)?;
    let loaded = tprf::sensor::load_sensor(&sensor_name)
        .with_context(|| format!("loading the sensor {sensor_name:?}"))?;
    let settings = settings_of(&args, provenance.as_ref());
    let template = SceneTemplate {
        path: &scene_path,
        text: &scene_text,
    };
    let outcomes = match &capture.data {
        CaptureData::Scope(shots) => {
            compare_shots(shots, template, &loaded.sensor, &settings, &capture_dir)?
        }
        CaptureData::Histogram(h) => compare_frames(
            h,
            template,
            &loaded.sensor,
            &settings,
            &capture_dir,
            args.envelope_from_reference,
        )?,
    };
    if outcomes.is_empty() {
        return Err(anyhow!(
            "{}: the capture holds no records",
            capture_dir.display()
        ))
        .fail_as(Failure::Verification);
    }
    let report = assemble(
        &capture,
        &capture_dir,
        &scene_path,
        &sensor_name,
        &settings,
        outcomes,
        began,
    )?;
    write_and_print(&args, &report)
}

/// The methods that rendered a comparison's records, each named once, in order of first use.
pub(super) fn method_names(used: impl Iterator<Item = Method>) -> String {
    let mut names: Vec<&str> = Vec::new();
    for m in used {
        if !names.contains(&m.name()) {
            names.push(m.name());
        }
    }
    names.join(", ")
}

/// Write report.json and report.html, then print the summary (or the JSON).
fn write_and_print(args: &CompareArgs, report: &CompareReport) -> Result<()> {
    let json = tprf::report::html::report_json(report);
    tprf::capture::write_file_atomically(&args.output, "report.json", json.as_bytes())?;
    let html = tprf::report::html::report_html(report);
    tprf::capture::write_file_atomically(&args.output, "report.html", html.as_bytes())?;
    let mut out = super::stdout::stdout();
    if args.json {
        writeln!(out, "{json}")?;
        return Ok(());
    }
    writeln!(out, "{}", report.title)?;
    for h in &report.headline {
        writeln!(out, "  {:<34} {:>12.6} {}", h.label, h.value, h.unit)?;
    }
    // A sweep can warn about hundreds of channels: the report lists them all.
    const PRINTED_WARNINGS: usize = 8;
    for w in report.warnings.iter().take(PRINTED_WARNINGS) {
        writeln!(out, "  warning: {w}")?;
    }
    if report.warnings.len() > PRINTED_WARNINGS {
        writeln!(
            out,
            "  ... and {} more warnings in the report",
            report.warnings.len() - PRINTED_WARNINGS
        )?;
    }
    writeln!(
        out,
        "report     {} (data: report.json)",
        args.output.join("report.html").display()
    )?;
    Ok(())
}

/// The sensor model: `--sensor`, else the one the capture records (a histogram capture's
/// sensor model, a simulated scope capture's front end).
pub(super) fn sensor_of(args: &CompareArgs, capture: &Capture, dir: &Path) -> Result<String> {
    let recorded = match &capture.data {
        CaptureData::Histogram(h) => Some(h.sensor_model.clone()),
        CaptureData::Scope(_) => capture
            .manifest
            .as_scope()
            .and_then(|m| m.simulated.as_ref())
            .and_then(|p| p.sensor.clone()),
    };
    match (&args.sensor, recorded) {
        (Some(s), _) => Ok(s.clone()),
        (None, Some(s)) => Ok(s),
        (None, None) => Err(anyhow!(
            "{}: the capture does not say which sensor took it; give --sensor (e.g. scope-photodiode)",
            dir.display()
        )),
    }
}

/// How records are simulated and fitted, from the command line (and, for a simulated capture,
/// its own render's seed and samples: its light came from that render, noise and all).
pub(super) fn settings_of(args: &CompareArgs, provenance: Option<&Provenance>) -> CompareSettings {
    CompareSettings {
        method: match args.method {
            CompareMethodArg::Cells => Method::Cells,
            CompareMethodArg::Path | CompareMethodArg::Auto => Method::Path,
        },
        auto_method: args.method == CompareMethodArg::Auto,
        samples: args.samples.or(provenance.map(|p| p.samples_per_pixel)),
        seed: args.seed.or(provenance.map(|p| p.render_seed)),
        per_bin: args.per_bin as usize,
        fit: FitSettings {
            shift_range_bins: (-args.max_offset_bins, args.max_offset_bins),
            ..FitSettings::default()
        },
        ..CompareSettings::default()
    }
}

/// Every shot of a scope capture against its simulation.
fn compare_shots(
    shots: &[tprf::capture::Shot],
    template: SceneTemplate,
    sensor: &tprf::sensor::Sensor,
    settings: &CompareSettings,
    capture_dir: &Path,
) -> Result<Vec<RecordOutcome>> {
    shots
        .iter()
        .map(|shot| {
            let volts: Vec<f64> = shot.waveform.volts.iter().map(|&v| f64::from(v)).collect();
            compare_scope_record(
                format!("shot {}", shot.record.index),
                BTreeMap::new(),
                format!("CH{}", shot.record.channel),
                &volts,
                shot.waveform.t0_s,
                shot.waveform.dt_s,
                template,
                &[],
                sensor,
                settings,
            )
            .with_context(|| format!("{}: shot {}", capture_dir.display(), shot.record.index))
        })
        .collect()
}

/// The histogram sensor with the capture's bin width where the capture reports one; whether
/// the width is calibrated.
pub(super) fn with_bin_width(
    sensor: &tprf::sensor::Sensor,
    width: BinWidth,
) -> (tprf::sensor::Sensor, bool) {
    let mut s = sensor.clone();
    match width {
        BinWidth::Reported { seconds } => {
            if let tprf::sensor::Readout::Histogram { bin_width_s, .. } = &mut s.readout {
                *bin_width_s = seconds;
            }
            (s, true)
        }
        BinWidth::Uncalibrated => (s, false),
    }
}

/// The sensor for one histogram frame: its own reference channel as the light envelope when
/// asked (and the frame has one), else the sensor as given.
pub(super) fn sensor_for_frame(
    sensor: &tprf::sensor::Sensor,
    frame: &tprf::capture::HistogramFrame,
    from_reference: bool,
) -> Result<tprf::sensor::Sensor> {
    if !from_reference {
        return Ok(sensor.clone());
    }
    let Some(reference) = &frame.reference else {
        return Err(anyhow!(
            "frame {} has no reference channel: --envelope-from-reference needs one",
            frame.index
        ))
        .fail_as(Failure::Input);
    };
    let tprf::sensor::Readout::Histogram { bin_width_s, .. } = sensor.readout else {
        return Err(anyhow!(
            "--envelope-from-reference needs a histogram sensor"
        ));
    };
    // The preset's mean envelope was made the same way: floor from bins 0-9, one sample per
    // histogram bin from time 0.
    let mut s = sensor.clone();
    s.light = tprf::sensor::light::reference_envelope(reference, 10, 0.0, bin_width_s)
        .with_context(|| format!("frame {}: its reference channel", frame.index))?;
    Ok(s)
}

/// Every frame of a histogram capture against its simulation.
fn compare_frames(
    capture: &HistogramCapture,
    template: SceneTemplate,
    sensor: &tprf::sensor::Sensor,
    settings: &CompareSettings,
    capture_dir: &Path,
    from_reference: bool,
) -> Result<Vec<RecordOutcome>> {
    let (sensor, calibrated) = with_bin_width(sensor, capture.bin_width);
    capture
        .frames
        .iter()
        .map(|frame| {
            let sensor = sensor_for_frame(&sensor, frame, from_reference)?;
            compare_histogram_record(
                format!("frame {}", frame.index),
                frame.parameters.values.clone(),
                &frame.zones,
                capture.zone_grid,
                calibrated,
                template,
                &[],
                &sensor,
                settings,
            )
            .with_context(|| format!("{}: frame {}", capture_dir.display(), frame.index))
        })
        .collect()
}

/// Record the built-in capture: the mock rig with its hidden unknowns, into OUTPUT/capture
/// (replaced if a previous run left one).
fn record_built_in(args: &CompareArgs) -> Result<PathBuf> {
    let dir = args.output.join("capture");
    if dir.join(tprf::capture::MANIFEST_FILE).exists() {
        std::fs::remove_dir_all(&dir)
            .with_context(|| format!("{}: cannot replace the previous capture", dir.display()))?;
    }
    let mock = args.device.starts_with("mock::");
    let options = ConnectOptions {
        mock_scene: args.scene.clone(),
        mock_rig: mock.then_some(BUILT_IN_RIG),
        ..ConnectOptions::default()
    };
    eprintln!(
        "recording a capture from {}{} into {}",
        args.device,
        if mock {
            " (with a cable delay, gain and offset the comparison is not told)"
        } else {
            ""
        },
        dir.display()
    );
    record(&mut Recording {
        device: &args.device,
        options: &options,
        settings: ScopeSettings::time_of_flight(1, 16),
        read_scale: true,
        until: super::capture::Until::shots(1),
        trigger_timeout: Duration::from_secs(10),
        output: &dir,
        pulser: None,
    })?;
    Ok(dir)
}

/// The scene file and its text: `--scene`, or the one a simulated capture names (the mock's
/// built-in plane included).
pub(super) fn scene_of(
    args: &CompareArgs,
    provenance: Option<&Provenance>,
) -> Result<(PathBuf, String)> {
    let path = match (&args.scene, provenance) {
        (Some(p), _) => p.clone(),
        (None, Some(p)) if p.scene == tprf::mock::source::DEFAULT_SCENE_NAME => {
            return Ok((
                PathBuf::from(p.scene.clone()),
                tprf::mock::source::DEFAULT_SCENE_JSON.to_string(),
            ));
        }
        (None, Some(p)) => PathBuf::from(&p.scene),
        (None, None) => {
            return Err(anyhow!(
                "the capture is of real light: give the --scene it was taken of"
            ));
        }
    };
    let text = tprf::scene::read_text(&path).fail_as(Failure::Input)?;
    Ok((path, text))
}

pub(super) fn sha256_file(path: &Path) -> String {
    use sha2::Digest;
    std::fs::read(path)
        .map(|b| {
            sha2::Sha256::digest(&b)
                .iter()
                .map(|x| format!("{x:02x}"))
                .collect()
        })
        .unwrap_or_default()
}

/// The figures the summary prints: for one record of one channel (a scope shot) its fit and
/// agreement; for several channels or records, medians over all of them and the centre
/// channel's (the middle of a zone grid) apart.
pub(super) fn headline(
    outcomes: &[RecordOutcome],
    figure: impl Fn(&str, f64, &str) -> HeadlineFigure,
) -> Vec<HeadlineFigure> {
    let channels: Vec<(
        &tprf::compare::report::ChannelReport,
        &tprf::compare::nuisance::NuisanceFit,
    )> = outcomes
        .iter()
        .flat_map(|o| o.report.channels.iter().zip(&o.fits))
        .collect();
    let (first, fit) = channels[0];
    let dt = first.axis.width_s;
    if channels.len() == 1 && first.unit == "V" {
        let hw = fit.half_widths_95();
        return vec![
            figure("Pearson r", first.metrics.pearson_r, ""),
            figure("normalised RMSE", first.metrics.nrmse, ""),
            figure("chi-square per dof", first.metrics.goodness_per_dof, ""),
            figure("peak time error", first.metrics.peak_error_ps, "ps"),
            figure("fitted delay", fit.shift_bins * dt * 1e9, "ns"),
            figure("  95% half-width", hw[2] * dt * 1e9, "ns"),
            figure("fitted gain", fit.gain, ""),
            figure("  95% half-width", hw[0], ""),
            figure("fitted offset", fit.background * 1e3, "mV"),
            figure("  95% half-width", hw[1] * 1e3, "mV"),
        ];
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let all = |f: &dyn Fn(&tprf::compare::report::ChannelReport) -> f64| {
        median(channels.iter().map(|(c, _)| f(c)).collect())
    };
    let mut figures = vec![
        figure("records", outcomes.len() as f64, ""),
        figure(
            "median Pearson r, all channels",
            all(&|c| c.metrics.pearson_r),
            "",
        ),
        figure(
            "median |peak error|, all channels",
            all(&|c| c.metrics.peak_error_bins.abs()),
            "bins",
        ),
        figure(
            "median deviance per dof",
            all(&|c| c.metrics.goodness_per_dof),
            "",
        ),
        figure(
            "median fitted offset",
            median(channels.iter().map(|(_, f)| f.shift_bins).collect()),
            "bins",
        ),
    ];
    // The centre of a zone grid (zone 5 of 3x3), when there is one.
    let centre = first.grid_position.and(
        outcomes[0]
            .report
            .channels
            .len()
            .checked_sub(1)
            .map(|n| n / 2),
    );
    if let Some(c) = centre {
        let in_centre: Vec<_> = outcomes.iter().map(|o| &o.report.channels[c]).collect();
        figures.extend([
            figure(
                &format!("median Pearson r, {}", in_centre[0].name),
                median(in_centre.iter().map(|c| c.metrics.pearson_r).collect()),
                "",
            ),
            figure(
                &format!("median |peak error|, {}", in_centre[0].name),
                median(
                    in_centre
                        .iter()
                        .map(|c| c.metrics.peak_error_bins.abs())
                        .collect(),
                ),
                "bins",
            ),
        ]);
    }
    figures
}

/// The report of a comparison: provenance, the records, the headline figures.
fn assemble(
    capture: &Capture,
    capture_dir: &Path,
    scene_path: &Path,
    sensor: &str,
    settings: &CompareSettings,
    outcomes: Vec<RecordOutcome>,
    began: Instant,
) -> Result<CompareReport> {
    let first = &outcomes[0];
    let sim = &first.simulated;
    let render_seconds: f64 = outcomes.iter().map(|o| o.simulated.seconds).sum();
    let effort = match sim.method {
        Method::Path => format!("{} samples per pixel, seed {}", sim.samples, sim.seed),
        Method::Cells => format!(
            "cell size {} m, eye grid {}",
            settings.render.cell_size_m, settings.render.eye_grid
        ),
    };
    let total = sim.tprf.total_sum();
    let render_error = if total > 0.0 {
        format!(
            "relative standard error of the rendered window total {:.2e}",
            sim.tprf.total_sum_variance().sqrt() / total
        )
    } else {
        "the render saw no light in the window".into()
    };
    let provenance = ReportProvenance {
        capture_path: capture_dir.display().to_string(),
        capture_sha256: sha256_file(&capture_dir.join(tprf::capture::MANIFEST_FILE)),
        capture_kind: capture.manifest.kind().name().into(),
        scene_path: scene_path.display().to_string(),
        scene_sha256: sim.scene_sha256.clone(),
        sensor: sensor.to_string(),
        method: method_names(outcomes.iter().map(|o| o.simulated.method)),
        effort,
        render_error,
        left_out: sim.tprf.left_out.note.clone(),
        noise_model: match capture.data {
            CaptureData::Scope(_) => "Gaussian, sigma estimated from the record's own baseline",
            CaptureData::Histogram(_) => "Poisson (deviance)",
        }
        .into(),
        render_seconds,
        compare_seconds: 0.0,
        created_utc: tprf::capture::utc_now_rfc3339(),
    };
    let mut report = CompareReport::new(
        format!(
            "{} beside {} through {}",
            capture_dir.display(),
            scene_path.display(),
            sensor
        ),
        provenance,
    );
    let figure = |label: &str, value: f64, unit: &str| HeadlineFigure {
        label: label.into(),
        value,
        unit: unit.into(),
    };
    report.headline = headline(&outcomes, figure);
    if let Some(rig) = capture
        .manifest
        .as_scope()
        .and_then(|m| m.simulated.as_ref())
        .and_then(|p| p.rig)
    {
        // How far each fit lies from what the mock hid, in its own standard errors: within 2 in
        // about 95 of 100 captures (tests/compare_mock.rs checks that coverage).
        let fit = &outcomes[0].fits[0];
        let se = fit.std_errors();
        let dt = outcomes[0].report.channels[0].axis.width_s;
        report.headline.extend([
            figure("mock's hidden delay", rig.cable_delay_s * 1e9, "ns"),
            figure(
                "  fit - hidden, standard errors",
                (fit.shift_bins - rig.cable_delay_s / dt) / se[2],
                "",
            ),
            figure("mock's hidden gain", rig.gain, ""),
            figure(
                "  fit - hidden, standard errors",
                (fit.gain - rig.gain) / se[0],
                "",
            ),
            figure("mock's hidden offset", rig.offset_v * 1e3, "mV"),
            figure(
                "  fit - hidden, standard errors",
                (fit.background - rig.offset_v) / se[1],
                "",
            ),
        ]);
    }
    for o in &outcomes {
        for c in &o.report.channels {
            for w in &c.warnings {
                report
                    .warnings
                    .push(format!("{} {}: {w}", o.report.label, c.name));
            }
        }
        report.warnings.extend(
            o.simulated
                .tprf
                .left_out
                .paths_at_depth_cap
                .gt(&0)
                .then(|| {
                    format!(
                        "{}: {} paths stopped at the depth cap",
                        o.report.label, o.simulated.tprf.left_out.paths_at_depth_cap
                    )
                }),
        );
    }
    report.records = outcomes.into_iter().map(|o| o.report).collect();
    report.provenance.compare_seconds = began.elapsed().as_secs_f64();
    Ok(report)
}
