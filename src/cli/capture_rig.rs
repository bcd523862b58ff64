//! `tprf capture --dialect tprf-rig --frames N`: histogram frames from tprf's own rig (the
//! firmware in `firmware/`) over a serial port, a TCP socket to a serial bridge, or the
//! in-process mock (`mock::tprf-rig`), through `tprf::stream::tprf_rig::record`.

use super::capture::CaptureArgs;
use super::exit::{FailAs, Failure};
use anyhow::{Context, Result, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use std::time::Duration;
use tprf::capture::BinWidth;
use tprf::device::resource::{Resource, SerialSettings};
use tprf::device::rig::DEFAULT_BAUD;
use tprf::device::transport::Transport;
use tprf::stream::tprf_rig::{RigCaptureError, RigCaptureSettings, record};

pub fn run(args: &CaptureArgs) -> Result<()> {
    let Some(frames) = args.frames else {
        return Err(anyhow!(
            "--dialect tprf-rig records histogram frames: give --frames N"
        ));
    };
    if !(args.frame_timeout_s.is_finite() && args.frame_timeout_s > 0.0) {
        return Err(anyhow!(
            "--frame-timeout-s must be a positive number of seconds"
        ));
    }
    let mut settings = RigCaptureSettings::new(frames);
    settings.frame_timeout = Duration::from_secs_f64(args.frame_timeout_s.min(86_400.0));
    settings.bin_width = match args.bin_width_ps {
        Some(ps) if !(ps.is_finite() && ps > 0.0) => {
            return Err(anyhow!(
                "--bin-width-ps {ps} is not a positive number of picoseconds"
            ));
        }
        Some(ps) => BinWidth::Reported { seconds: ps / 1e12 },
        None => BinWidth::Uncalibrated,
    };
    settings.rate_hz = args.rate_hz;
    settings.spad_map = args.spad_map;
    let port: Box<dyn Transport> = match tprf::device::resource::parse(&args.device) {
        Err(e) => return Err(anyhow!("{}: {e}", args.device)).fail_as(Failure::Input),
        Ok(Resource::Mock { name }) if name == tprf::mock::rig::MOCK_RIG_NAME => {
            in_process_rig(args)?
        }
        Ok(Resource::Serial { port, settings }) => open(&Resource::Serial {
            port,
            settings: Some(settings.unwrap_or(SerialSettings {
                baud: DEFAULT_BAUD,
                ..SerialSettings::default()
            })),
        })?,
        Ok(tcp @ Resource::Tcp { .. }) => open(&tcp)?,
        Ok(other) => {
            return Err(anyhow!(
                "{other}: tprf's rig is reached on a serial port (ASRL/dev/ttyACM0::INSTR), a TCP \
                 socket to a serial bridge, or in process as mock::{}",
                tprf::mock::rig::MOCK_RIG_NAME
            ))
            .fail_as(Failure::Input);
        }
    };
    // Ctrl-C ends the capture between reads, keeping every frame taken.
    super::interrupt::poll_instead();
    eprintln!("reading tprf rig histograms from {}", port.describe());
    let bar = ProgressBar::new(u64::from(frames));
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} frames")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let outcome = match record(
        port,
        &args.output,
        &settings,
        &super::interrupt::requested,
        &mut |n| bar.set_position(u64::from(n)),
    ) {
        Ok(outcome) => outcome,
        Err(RigCaptureError::Capture(e)) => return Err(e.into()),
        Err(e) => return Err(anyhow!("{e}")).fail_as(Failure::Device),
    };
    bar.finish_and_clear();
    let m = &outcome.manifest;
    let id = &outcome.identity;
    let dropped = match outcome.firmware_dropped {
        Some(n) => format!(", {n} dropped by the firmware by its own count"),
        None => String::new(),
    };
    let summary = format!(
        "{} frames and {} gaps ({} sequence numbers missing, {} frames refused by their checks{dropped}; \
         {} bytes kept in stream.raw.bin) from {} (firmware {}.{}.{}, {:?}) in {}",
        m.frames,
        m.gaps,
        outcome.missing_frames,
        outcome.refused_frames,
        outcome.bytes,
        m.resource,
        id.firmware_version[0],
        id.firmware_version[1],
        id.firmware_version[2],
        id.board,
        args.output.display()
    );
    super::capture_text::report_stop(&outcome.stop, &summary)
}

fn open(resource: &Resource) -> Result<Box<dyn Transport>> {
    tprf::device::transport::open::open(resource, Duration::from_millis(100))
        .map_err(|e| anyhow!("{e}"))
        .fail_as(Failure::Device)
}

/// The binary mock rig in this process, its histograms rendered from `--scene`.
fn in_process_rig(args: &CaptureArgs) -> Result<Box<dyn Transport>> {
    use std::sync::Arc;
    use tprf::mock::rig::{InProcessRig, MOCK_RIG_NAME};
    use tprf::mock::rig_faults::RigFaults;
    use tprf::mock::tmf882x_text::{DEFAULT_SENSOR, TextRig};
    let sensor = tprf::sensor::load_sensor(DEFAULT_SENSOR).context("loading the tmf8820 preset")?;
    let histograms = TextRig::render(args.scene.as_deref(), &sensor, 1)
        .context("preparing the mock rig's histograms")?;
    Ok(Box::new(
        tprf::device::transport::memory::MemoryTransport::new(
            InProcessRig::start(Arc::new(histograms), RigFaults::default()),
            format!("mock::{MOCK_RIG_NAME}"),
        ),
    ))
}
