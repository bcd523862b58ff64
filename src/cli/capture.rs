//! `tprf capture`: record shots from a scope into a capture bundle, shot by shot, or, with
//! `--dialect tmf882x-text`, histogram frames from an ams TMF882x rig's text stream
//! (`capture_text.rs`).

use super::exit::{FailAs, Failure};
use anyhow::{Result, anyhow};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;
use tprf::capture::CaptureWriter;
use tprf::device::scope::ScopeSettings;
use tprf::open::{ConnectOptions, connect};

#[derive(Args)]
pub struct CaptureArgs {
    /// The scope: TCPIP0::HOST::5025::SOCKET, ASRL/dev/ttyACM0::INSTR, mock::rigol-ds1000z,
    /// replay::PATH; with --dialect tmf882x-text the rig's serial port,
    /// ASRL/dev/ttyACM0::1000000::INSTR (1 000 000 baud when the resource gives none).
    #[arg(long)]
    pub(super) device: String,
    /// What the device speaks: SCPI (a scope, found by *IDN?) unless told `tmf882x-text`, the
    /// ams TMF882x Arduino driver's stream of #Raw and #Obj lines.
    #[arg(long, value_parser = ["tmf882x-text"])]
    pub(super) dialect: Option<String>,
    /// --dialect tmf882x-text: the histogram frames to record.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000_000))]
    pub(super) frames: Option<u32>,
    /// --dialect tmf882x-text: end the capture (complete: false) when no frame has come for
    /// this many seconds.
    #[arg(long, default_value_t = 5.0)]
    pub(super) frame_timeout_s: f64,
    /// --dialect tmf882x-text: the bin width to record, picoseconds (the stream does not carry
    /// it; default: uncalibrated).
    #[arg(long)]
    pub(super) bin_width_ps: Option<f64>,
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=8))]
    channel: u8,
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    shots: u32,
    /// Acquisitions the scope averages per shot.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=65536))]
    average: u32,
    /// The capture folder to create.
    #[arg(short, long)]
    pub(super) output: PathBuf,
    /// Vertical scale; when not given, the scope's own (the front panel's, or a tprf mock's
    /// autoscale of its pulse) is read and kept.
    #[arg(long)]
    volts_per_div: Option<f64>,
    #[arg(long, default_value_t = 0.0)]
    offset_v: f64,
    #[arg(long, default_value_t = 5e-9)]
    seconds_per_div: f64,
    /// Time of the screen centre after the trigger.
    #[arg(long, default_value_t = 20e-9)]
    delay_s: f64,
    #[arg(long, default_value_t = 0.0)]
    trigger_level_v: f64,
    /// How long to wait for each trigger, seconds.
    #[arg(long, default_value_t = 10.0)]
    trigger_timeout_s: f64,
    /// mock:: devices only: the scene (default: the built-in plane) and the memory depth (the
    /// most points per record; fast time bases give fewer, at the instrument's top rate).
    #[arg(long)]
    scene: Option<PathBuf>,
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=24_000_000))]
    points: u64,
}

pub fn run(args: CaptureArgs) -> Result<()> {
    if args.dialect.is_some() {
        return super::capture_text::run(&args);
    }
    if args.frames.is_some() || args.bin_width_ps.is_some() {
        return Err(anyhow!(
            "--frames and --bin-width-ps are for --dialect tmf882x-text; a scope takes --shots"
        ));
    }
    let mut settings = ScopeSettings::time_of_flight(args.channel, args.average);
    if let Some(v) = args.volts_per_div {
        settings.vertical.volts_per_div = v;
    }
    settings.vertical.offset_v = args.offset_v;
    settings.timebase.seconds_per_div = args.seconds_per_div;
    settings.timebase.delay_s = args.delay_s;
    settings.trigger.level_v = args.trigger_level_v;
    settings.validate()?;
    if !(args.trigger_timeout_s.is_finite() && args.trigger_timeout_s > 0.0) {
        return Err(anyhow!(
            "--trigger-timeout-s must be a positive number of seconds"
        ));
    }
    let trigger_timeout = Duration::from_secs_f64(args.trigger_timeout_s.min(86_400.0));
    let options = ConnectOptions {
        mock_scene: args.scene.clone(),
        mock_record_points: args.points as usize,
        ..ConnectOptions::default()
    };
    let manifest = record(&Recording {
        device: &args.device,
        options: &options,
        settings,
        read_scale: args.volts_per_div.is_none(),
        shots: args.shots,
        trigger_timeout,
        output: &args.output,
    })?;
    let mut out = super::stdout::stdout();
    let first = manifest.shots.first();
    writeln!(
        out,
        "captured {} shots of {} points at {:.4} GS/s from {} into {}",
        manifest.shots.len(),
        first.map_or(0, |s| s.points),
        first.map_or(0.0, |s| s.sample_rate_hz / 1e9),
        manifest.instrument,
        args.output.display()
    )?;
    Ok(())
}

/// What to record and where.
pub(super) struct Recording<'a> {
    pub device: &'a str,
    pub options: &'a ConnectOptions,
    pub settings: ScopeSettings,
    /// Read the scope's own vertical scale instead of setting one.
    pub read_scale: bool,
    pub shots: u32,
    pub trigger_timeout: Duration,
    pub output: &'a std::path::Path,
}

/// Connect, configure and record `shots` into a new bundle, shot by shot: a fault or Ctrl-C
/// keeps every shot already taken (`complete: false`).
pub(super) fn record(r: &Recording) -> Result<tprf::capture::ScopeManifest> {
    let mut settings = r.settings;
    // Ctrl-C stops the capture between shots, keeping every shot taken.
    super::interrupt::poll_instead();

    let mut connection = connect(&r.device, r.options)
        .map_err(|e| anyhow!("{e}"))
        .fail_as(connect_failure(&r.device))?;
    eprintln!(
        "connected: {} ({})",
        connection.identity, connection.resource
    );
    if r.read_scale {
        settings.vertical.volts_per_div = connection
            .scope
            .read_volts_per_div(settings.channel)
            .map_err(|e| {
                anyhow!("reading the scope's vertical scale (or give --volts-per-div): {e}")
            })
            .fail_as(Failure::Device)?;
        settings.validate()?;
    }
    connection
        .scope
        .configure(&settings)
        .map_err(|e| anyhow!("applying the settings: {e}"))
        .fail_as(Failure::Device)?;
    let mut writer = CaptureWriter::create(
        r.output,
        &connection.resource,
        connection.identity.clone(),
        connection.scope.dialect(),
        settings,
        r.shots,
        connection.simulated.clone(),
    )?;

    let bar = ProgressBar::new(u64::from(r.shots));
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} shots")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    for shot in 1..=r.shots {
        if super::interrupt::requested() {
            bar.abandon();
            let kept = shot - 1;
            writer.abandon(&format!("interrupted (Ctrl-C) after {kept} shots"))?;
            return Err(anyhow!(
                "interrupted: {kept} of {} shots kept in {} (complete: false)",
                r.shots,
                r.output.display()
            ))
            .fail_as(Failure::Interrupted);
        }
        let result = connection
            .scope
            .acquire(settings.channel, r.trigger_timeout);
        match result {
            Ok(waveform) => writer.add_shot(&waveform)?,
            Err(err) => {
                bar.abandon();
                let kept = shot - 1;
                writer.abandon(&format!("device fault at shot {shot}: {err}"))?;
                // A device fault, whatever its io kind (a socket's BrokenPipe included: only
                // standard output's own broken pipe, marked by `stdout::Marked`, ends quietly).
                return Err(anyhow!(
                    "shot {shot}: {err}; {kept} earlier shots kept in {} (complete: false)",
                    r.output.display()
                ))
                .fail_as(Failure::Device);
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(writer.finish()?)
}

/// How a failure to open `device` counts: a malformed resource string, or a simulated or replayed
/// scope (which fail only on their input files), is an input error; anything else a device fault.
fn connect_failure(device: &str) -> Failure {
    let local = device.starts_with("mock::") || device.starts_with("replay::");
    if local || tprf::device::resource::parse(device).is_err() {
        Failure::Input
    } else {
        Failure::Device
    }
}
