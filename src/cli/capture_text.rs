//! `tprf capture --dialect tmf882x-text --frames N`: histogram frames from an ams TMF882x rig's
//! text stream (a serial port, or a TCP socket to a serial bridge) into a histogram capture,
//! through `tprf::stream::tmf882x_text::record`.

use super::capture::CaptureArgs;
use super::exit::{FailAs, Failure};
use anyhow::{Result, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::time::Duration;
use tprf::capture::BinWidth;
use tprf::device::resource::{Resource, SerialSettings};
use tprf::stream::tmf882x_text::{DEFAULT_BAUD, Stop, TextCaptureSettings, record};

pub fn run(args: &CaptureArgs) -> Result<()> {
    let Some(frames) = args.frames else {
        return Err(anyhow!(
            "--dialect tmf882x-text records histogram frames: give --frames N"
        ));
    };
    if !(args.frame_timeout_s.is_finite() && args.frame_timeout_s > 0.0) {
        return Err(anyhow!(
            "--frame-timeout-s must be a positive number of seconds"
        ));
    }
    let bin_width = match args.bin_width_ps {
        Some(ps) if !(ps.is_finite() && ps > 0.0) => {
            return Err(anyhow!(
                "--bin-width-ps {ps} is not a positive number of picoseconds"
            ));
        }
        Some(ps) => BinWidth::Reported { seconds: ps / 1e12 },
        None => BinWidth::Uncalibrated,
    };
    let resource = match tprf::device::resource::parse(&args.device) {
        Err(e) => return Err(anyhow!("{}: {e}", args.device)).fail_as(Failure::Input),
        Ok(Resource::Serial { port, settings }) => Resource::Serial {
            port,
            settings: Some(settings.unwrap_or(SerialSettings {
                baud: DEFAULT_BAUD,
                ..SerialSettings::default()
            })),
        },
        Ok(tcp @ Resource::Tcp { .. }) => tcp,
        Ok(other) => {
            return Err(anyhow!(
                "{other}: the tmf882x-text stream is read from a serial port \
                 (ASRL/dev/ttyACM0::1000000::INSTR) or a TCP socket to a serial bridge"
            ))
            .fail_as(Failure::Input);
        }
    };
    // Ctrl-C ends the capture between reads, keeping every frame taken.
    super::interrupt::poll_instead();
    let mut port = tprf::device::transport::open::open(&resource, Duration::from_millis(100))
        .map_err(|e| anyhow!("{e}"))
        .fail_as(Failure::Device)?;
    eprintln!(
        "reading the ams TMF882x text stream from {}",
        port.describe()
    );
    let mut settings = TextCaptureSettings::new(frames);
    settings.frame_timeout = Duration::from_secs_f64(args.frame_timeout_s.min(86_400.0));
    settings.bin_width = bin_width;

    let bar = ProgressBar::new(u64::from(frames));
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} frames")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let outcome = record(
        port.as_mut(),
        &args.output,
        &settings,
        &super::interrupt::requested,
        &mut |n| bar.set_position(u64::from(n)),
    )?;
    bar.finish_and_clear();
    let m = &outcome.manifest;
    let summary = format!(
        "{} frames and {} gaps ({} other lines skipped, {} bytes kept in stream.raw.txt) from {} in {}",
        m.frames,
        m.gaps,
        outcome.skipped_lines,
        outcome.bytes,
        m.resource,
        args.output.display()
    );
    report_stop(&outcome.stop, &summary)
}

/// How a streamed capture's command ends: the summary on stdout when complete, else an error
/// with the command's exit code for why it stopped (interrupted, or the device).
pub(super) fn report_stop(stop: &Stop, summary: &str) -> Result<()> {
    match stop {
        Stop::Complete => {
            writeln!(super::stdout::stdout(), "captured {summary}")?;
            Ok(())
        }
        Stop::Interrupted => Err(anyhow!("interrupted: kept {summary} (complete: false)"))
            .fail_as(Failure::Interrupted),
        Stop::NoFrames(why) | Stop::Port(why) => {
            Err(anyhow!("{why}; kept {summary} (complete: false)")).fail_as(Failure::Device)
        }
    }
}
