//! `tprf export CAPTURE -o FILE.sr`: a scope capture as a sigrok session, one analog channel
//! per shot (`CH1 shot 1`, ...), for `sigrok-cli -i` and PulseView. sigrok keeps a whole number
//! of hertz and no time origin: the rate is rounded (with a note when that changes it) and
//! the shots' start times are not carried.

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::PathBuf;
use tprf::capture::read_capture;
use tprf::export::sigrok_sr::{AnalogChannel, encode_session, rate_text};

#[derive(Clone, Copy, ValueEnum)]
pub enum ExportFormat {
    /// A sigrok session file (.sr, format 2): float32 analog channels.
    Sr,
}

#[derive(Args)]
pub struct ExportArgs {
    /// The capture folder to export (a scope capture).
    capture: PathBuf,
    /// The file to write.
    #[arg(short, long)]
    output: PathBuf,
    #[arg(long, value_enum, default_value = "sr")]
    format: ExportFormat,
}

pub fn run(args: ExportArgs) -> Result<()> {
    let ExportFormat::Sr = args.format;
    let capture = read_capture(&args.capture).map_err(|e| anyhow!("{e}"))?;
    let shots = capture.shots();
    let Some(first) = shots.first() else {
        bail!(
            "{}: no scope shots to export (a histogram capture, or an empty one)",
            args.capture.display()
        );
    };
    let dt = first.waveform.dt_s;
    for (i, shot) in shots.iter().enumerate() {
        let w = &shot.waveform;
        if w.volts.len() != first.waveform.volts.len() {
            bail!(
                "{}: shot {} has {} points, shot 1 {}: a sigrok session's channels share one sample count",
                args.capture.display(),
                i + 1,
                w.volts.len(),
                first.waveform.volts.len()
            );
        }
        if (w.dt_s - dt).abs() > 1e-9 * dt.abs() {
            bail!(
                "{}: shot {} is sampled every {} s, shot 1 every {dt} s: a sigrok session has one rate",
                args.capture.display(),
                i + 1,
                w.dt_s
            );
        }
    }
    if !(dt.is_finite() && dt > 0.0) {
        bail!(
            "{}: shot 1's sample interval {dt} s is not positive",
            args.capture.display()
        );
    }
    let exact = 1.0 / dt;
    let rate = exact.round();
    if (rate - exact).abs() > 1e-9 * exact {
        eprintln!(
            "note: the rate {exact} Hz is written as {} (sigrok keeps whole hertz)",
            rate_text(rate as u64)
        );
    }
    let names: Vec<String> = shots
        .iter()
        .enumerate()
        .map(|(i, s)| format!("CH{} shot {}", s.waveform.channel, i + 1))
        .collect();
    let channels: Vec<AnalogChannel<'_>> = shots
        .iter()
        .zip(&names)
        .map(|(s, name)| AnalogChannel {
            name,
            samples: &s.waveform.volts,
        })
        .collect();
    let writer = format!("tprf {}", env!("CARGO_PKG_VERSION"));
    let bytes = encode_session(rate, &channels, &writer).map_err(|e| anyhow!("{e}"))?;
    tprf::files::write_atomically(&args.output, &bytes)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    let mut out = super::stdout::stdout();
    writeln!(
        out,
        "wrote {} shots of {} points at {} as a sigrok session to {}",
        shots.len(),
        first.waveform.volts.len(),
        rate_text(rate as u64),
        args.output.display()
    )?;
    Ok(())
}
