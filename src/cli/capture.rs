//! `tprf capture`: record shots from a scope into a capture bundle, shot by shot, or, with
//! `--dialect tmf882x-text`, histogram frames from an ams TMF882x rig's text stream
//! (`capture_text.rs`), or with `--dialect tprf-rig` from tprf's own rig firmware
//! (`capture_rig.rs`); with `--rig`, each shot lit by tprf's rig firing its pulser
//! (`capture_pulsed.rs`).

use super::exit::{FailAs, Failure};
use anyhow::{Result, anyhow};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tprf::capture::CaptureWriter;
use tprf::device::scope::ScopeSettings;
use tprf::open::{ConnectOptions, connect};

#[derive(Args)]
pub struct CaptureArgs {
    /// The scope: TCPIP0::HOST::PORT::SOCKET (raw SCPI: DS1000Z 5555, SDS and InfiniiVision
    /// 5025, MSO4/5/6 4000), ASRL/dev/ttyACM0::INSTR, mock::rigol-ds1000z, replay::PATH; with
    /// --dialect tmf882x-text the rig's serial port, ASRL/dev/ttyACM0::1000000::INSTR
    /// (1 000 000 baud when the resource gives none).
    #[arg(long)]
    pub(super) device: String,
    /// What the device speaks: SCPI (a scope, found by *IDN?) unless told `tmf882x-text`, the
    /// ams TMF882x Arduino driver's stream of #Raw and #Obj lines, or `tprf-rig`, the framed
    /// binary protocol of tprf's own rig firmware (firmware/; mock::tprf-rig in process).
    #[arg(long, value_parser = ["tmf882x-text", "tprf-rig"])]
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
    /// --dialect tprf-rig: histogram frames per second asked of the firmware (1-30; the Pico
    /// reads about 10 a second at most).
    #[arg(long, default_value_t = tprf::stream::tprf_rig::DEFAULT_RATE_HZ,
          value_parser = clap::value_parser!(u16).range(1..=30))]
    pub(super) rate_hz: u16,
    /// --dialect tprf-rig: the TMF882x SPAD map to stream (1, 2, 3, 6, 11 or 12: 3 x 3 zones).
    #[arg(long, default_value_t = tprf::stream::tprf_rig::DEFAULT_SPAD_MAP)]
    pub(super) spad_map: u8,
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=8))]
    channel: u8,
    /// Shots to take (default 1, or no count when --time or --continuous ends the capture).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    shots: Option<u32>,
    /// Stop after this many seconds (checked between shots; the shot under way is finished).
    #[arg(long)]
    time: Option<f64>,
    /// Capture until Ctrl-C (or --shots / --time, if given): Ctrl-C then ends the capture
    /// complete, with every shot taken.
    #[arg(long)]
    continuous: bool,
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
    /// Time base. The record spans the screen at the instrument's top rate (up to the memory
    /// depth): the default, 50 ns/div, gives 600 ns, 600 points on a DS1054Z (12 div x 50 ns at
    /// 1 GSa/s), the pulse of a few ns and its tail at 1 ns a point; 5e-9 zooms in on the pulse
    /// alone (60 points there), 100e-9 gives 1200 points over 1.2 us.
    #[arg(long, default_value_t = 50e-9)]
    seconds_per_div: f64,
    /// Time of the screen centre after the trigger.
    #[arg(long, default_value_t = 20e-9)]
    delay_s: f64,
    /// Trigger level, volts (default 0, or 1.65 V with --rig: the middle of its 3.3 V logic).
    #[arg(long)]
    trigger_level_v: Option<f64>,
    /// The channel the scope triggers on (default: --channel, or 2 with --rig: the rig's
    /// trigger output wired to channel 2, the photodiode to --channel).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=8))]
    trigger_channel: Option<u8>,
    #[command(flatten)]
    pulsed: super::capture_pulsed::PulsedArgs,
    /// How long to wait for each trigger, seconds.
    #[arg(long, default_value_t = 10.0)]
    trigger_timeout_s: f64,
    /// mock:: devices only: the scene (default: the built-in plane) and the memory depth (the
    /// most points per record; fast time bases give fewer, at the instrument's top rate).
    #[arg(long)]
    pub(super) scene: Option<PathBuf>,
    /// (At most the instrument's: DS1054Z 24 M, SDS1202X-E 14 M, DSOX3024T 4 M, MSO44 31.25 M.)
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=31_250_000))]
    points: u64,
}

pub fn run(args: CaptureArgs) -> Result<()> {
    match args.dialect.as_deref() {
        Some(tprf::device::rig::DIALECT) => return super::capture_rig::run(&args),
        Some(_) => return super::capture_text::run(&args),
        None => {}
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
    let rigged = args.pulsed.rig.is_some();
    settings.trigger.level_v = args.trigger_level_v.unwrap_or(if rigged {
        super::capture_pulsed::RIG_TRIGGER_LEVEL_V
    } else {
        0.0
    });
    settings.trigger.channel = args.trigger_channel.unwrap_or(match rigged {
        true if args.channel == 2 => 1,
        true => 2,
        false => args.channel,
    });
    settings.validate()?;
    if !(args.trigger_timeout_s.is_finite() && args.trigger_timeout_s > 0.0) {
        return Err(anyhow!(
            "--trigger-timeout-s must be a positive number of seconds"
        ));
    }
    let trigger_timeout = Duration::from_secs_f64(args.trigger_timeout_s.min(86_400.0));
    if let Some(t) = args.time
        && !(t.is_finite() && t > 0.0 && t <= 1e7)
    {
        return Err(anyhow!(
            "--time {t}: give a positive number of seconds (at most 1e7)"
        ));
    }
    let until = Until {
        shots: args
            .shots
            .or((args.time.is_none() && !args.continuous).then_some(1)),
        time: args.time.map(Duration::from_secs_f64),
        ctrl_c_ends: args.continuous,
    };
    // The output is checked before any instrument is opened, the rig included.
    tprf::capture::check_bundle_target(&args.output)?;
    let (pulser, trigger_line) = match args.pulsed.open(&args.device, settings.trigger.channel)? {
        Some((pulser, line)) => (Some(pulser), line),
        None => (None, None),
    };
    let options = ConnectOptions {
        mock_scene: args.scene.clone(),
        mock_record_points: args.points as usize,
        mock_trigger_line: trigger_line,
        ..ConnectOptions::default()
    };
    let manifest = record(&mut Recording {
        device: &args.device,
        options: &options,
        settings,
        read_scale: args.volts_per_div.is_none(),
        until,
        trigger_timeout,
        output: &args.output,
        pulser,
    })?;
    let mut out = super::stdout::stdout();
    let first = manifest.shots.first();
    if let Some(shot) = first
        && shot.points < SHORT_RECORD
    {
        eprintln!(
            "note: {} points per shot: the record spans the screen ({}) at {:.4} GS/s; a slower \
             --seconds-per-div gives more points at the same rate, up to the memory depth",
            shot.points,
            tprf::device::scope::limits::si(shot.points as f64 * shot.dt_s, "s"),
            shot.sample_rate_hz / 1e9
        );
    }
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

/// Fewer points than this per shot earn a note saying why, and how to get more.
const SHORT_RECORD: usize = 500;

/// When a capture ends: after `shots`, after `time`, or at Ctrl-C when `ctrl_c_ends` (else
/// Ctrl-C interrupts it, `complete: false`); whichever comes first.
#[derive(Debug, Clone, Copy)]
pub(super) struct Until {
    pub shots: Option<u32>,
    pub time: Option<Duration>,
    pub ctrl_c_ends: bool,
}

impl Until {
    pub fn shots(n: u32) -> Until {
        Until {
            shots: Some(n),
            time: None,
            ctrl_c_ends: false,
        }
    }
}

/// What to record and where.
pub(super) struct Recording<'a> {
    pub device: &'a str,
    pub options: &'a ConnectOptions,
    pub settings: ScopeSettings,
    /// Read the scope's own vertical scale instead of setting one.
    pub read_scale: bool,
    pub until: Until,
    pub trigger_timeout: Duration,
    pub output: &'a std::path::Path,
    /// The rig that fires each shot's light (`--rig`), armed; disarmed when the capture ends.
    pub pulser: Option<super::capture_pulsed::ShotPulser>,
}

/// Connect, configure and record `shots` into a new bundle, shot by shot: a fault or Ctrl-C
/// keeps every shot already taken (`complete: false`).
pub(super) fn record(r: &mut Recording) -> Result<tprf::capture::ScopeManifest> {
    let mut settings = r.settings;
    // Ctrl-C (or SIGTERM, SIGHUP) stops the capture between shots, keeping every shot taken.
    super::interrupt::poll_instead();
    // Before the instrument is opened: an output that cannot hold the capture fails at once,
    // not after connecting and configuring a scope.
    tprf::capture::check_bundle_target(r.output)?;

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
        .map_err(|e| {
            // A setting beyond the instrument's limits is the user's to change, not a fault.
            let kind = match e {
                tprf::device::scope::ScopeError::BadSetting(_) => Failure::Input,
                _ => Failure::Device,
            };
            (anyhow!("applying the settings: {e}"), kind)
        })
        .map_err(|(e, kind)| super::exit::mark(e, kind))?;
    // What the instrument applied (a scale rounded to its steps) is what the capture records.
    let applied = connection
        .scope
        .read_back(&settings)
        .map_err(|e| anyhow!("reading back the applied settings: {e}"))
        .fail_as(Failure::Device)?;
    let until = r.until;
    let mut writer = CaptureWriter::create(
        r.output,
        &connection.resource,
        connection.identity.clone(),
        connection.scope.dialect(),
        applied,
        until.shots.unwrap_or(0),
        connection.simulated.clone(),
    )?;
    writer.set_requested_settings(settings)?;
    if let Some(pulser) = &r.pulser {
        writer.set_pulser(pulser.record().clone())?;
        let p = &pulser.record().pulse;
        eprintln!(
            "the rig {} fires {} pulse(s) of {} ns every {} ns per shot, its trigger on channel {}",
            pulser.record().resource,
            p.count,
            p.width_ns,
            p.period_ns,
            pulser.record().trigger_channel
        );
    }
    if applied != settings {
        eprintln!(
            "the instrument applied {:e} V/div, {:e} s/div, {} averages (asked {:e}, {:e}, {})",
            applied.vertical.volts_per_div,
            applied.timebase.seconds_per_div,
            applied.averages,
            settings.vertical.volts_per_div,
            settings.timebase.seconds_per_div,
            settings.averages
        );
    }

    let bar = match until.shots {
        Some(n) if until.time.is_none() => {
            let bar = ProgressBar::new(u64::from(n));
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} shots",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar
        }
        _ => {
            let bar = ProgressBar::new_spinner();
            bar.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {pos} shots")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            bar
        }
    };
    let started = Instant::now();
    let mut taken: u32 = 0;
    loop {
        if until.shots.is_some_and(|n| taken >= n) {
            break;
        }
        if until.time.is_some_and(|t| started.elapsed() >= t) {
            break;
        }
        if taken == MAX_SHOTS {
            break;
        }
        if super::interrupt::requested() {
            if until.ctrl_c_ends {
                eprintln!("Ctrl-C: the capture ends with {taken} shots");
                break;
            }
            bar.abandon();
            let signal = super::interrupt::signal_name();
            writer.abandon(&format!("interrupted by {signal} after {taken} shots"))?;
            return Err(anyhow!(
                "interrupted by {signal}: {taken} of {} shots kept in {} (complete: false)",
                until.shots.unwrap_or(taken),
                r.output.display()
            ))
            .fail_as(Failure::Interrupted);
        }
        let shot = taken + 1;
        let result = match &mut r.pulser {
            None => connection
                .scope
                .acquire(settings.channel, r.trigger_timeout)
                .map(|waveform| (waveform, None))
                .map_err(anyhow::Error::from),
            Some(pulser) => super::capture_pulsed::fired_shot(
                &mut connection.scope,
                pulser,
                settings.channel,
                r.trigger_timeout,
            )
            .map(|(waveform, fire)| (waveform, Some(fire))),
        }
        .and_then(|(waveform, fire)| {
            let errors = connection.scope.drain_errors()?;
            Ok((waveform, fire, errors))
        });
        match result {
            Ok((waveform, fire, errors)) => {
                writer.add_instrument_errors(shot, &errors)?;
                if let Some(refusing) = errors.iter().find(|e| e.refuses_capture()) {
                    bar.abandon();
                    let why = format!(
                        "the instrument reported {refusing} after shot {shot}: its record is not \
                         the one asked for, so it is not kept"
                    );
                    writer.abandon(&why)?;
                    return Err(anyhow!(
                        "{why}; {taken} earlier shots kept in {} (complete: false)",
                        r.output.display()
                    ))
                    .fail_as(Failure::Device);
                }
                for e in &errors {
                    eprintln!("instrument error after shot {shot} (recorded): {e}");
                }
                let added = match fire {
                    Some(fire) => writer.add_fired_shot(&waveform, fire),
                    None => writer.add_shot(&waveform),
                };
                if let Err(err) = added {
                    bar.abandon();
                    // A full disk, say: the shot's files were not renamed into place. Record why
                    // in the manifest if it can still be written (it is small); if not, the
                    // manifest on disk is the last whole one, listing every shot kept.
                    let recorded = writer
                        .abandon(&format!("writing shot {shot} failed: {err}"))
                        .is_ok();
                    return Err(anyhow!(
                        "{err}; {taken} earlier shots kept in {} (complete: false{})",
                        r.output.display(),
                        if recorded {
                            ", the reason recorded"
                        } else {
                            "; the reason could not be recorded"
                        }
                    ));
                }
            }
            Err(err) => {
                bar.abandon();
                writer.abandon(&format!("device fault at shot {shot}: {err:#}"))?;
                // A device fault, whatever its io kind (a socket's BrokenPipe included: only
                // standard output's own broken pipe, marked by `stdout::Marked`, ends quietly).
                return Err(anyhow!(
                    "shot {shot}: {err:#}; {taken} earlier shots kept in {} (complete: false)",
                    r.output.display()
                ))
                .fail_as(Failure::Device);
            }
        }
        taken = shot;
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(pulser) = &mut r.pulser
        && let Err(e) = pulser.disarm()
    {
        // Every shot is on disk; the rig's watchdog disarms it when the host goes quiet.
        eprintln!("warning: disarming the rig after the capture: {e}");
    }
    if until.shots != Some(taken) {
        // Ended by time or by Ctrl-C, as asked: the shots taken are the ones requested.
        writer.set_shots_requested(taken);
    }
    Ok(writer.finish()?)
}

/// The most shots one capture takes (a bundle's numbering and `--shots`' own bound).
const MAX_SHOTS: u32 = 1_000_000;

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
