//! `tprf export CAPTURE -o FILE.sr`: a scope capture as a sigrok session, one analog channel
//! per shot (`CH1 shot 1`, ...), for `sigrok-cli -i` and PulseView; `--format csv` (or a name
//! ending in .csv) in sigrok's CSV layout. sigrok keeps a whole number of hertz and no time
//! origin: the rate is rounded (with a note when that changes it) and the shots' start times
//! are not carried.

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
    /// sigrok's CSV layout (comments, a label line of units, a row per sample), every value
    /// written so it reads back to the same float32.
    Csv,
}

#[derive(Args)]
pub struct ExportArgs {
    /// The capture folder to export (a scope capture).
    capture: PathBuf,
    /// The file to write.
    #[arg(short, long)]
    output: PathBuf,
    /// The format; by default the output name's extension says it (.sr or .csv).
    #[arg(long, value_enum)]
    format: Option<ExportFormat>,
}

pub fn run(args: ExportArgs) -> Result<()> {
    let format = match args.format {
        Some(f) => f,
        None => match args.output.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("csv") => ExportFormat::Csv,
            Some(e) if e.eq_ignore_ascii_case("sr") => ExportFormat::Sr,
            _ => bail!(
                "{}: say the format with --format sr|csv, or name the file .sr or .csv",
                args.output.display()
            ),
        },
    };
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
    let (bytes, what) = match format {
        ExportFormat::Sr => (
            encode_session(rate, &channels, &writer).map_err(|e| anyhow!("{e}"))?,
            "a sigrok session",
        ),
        ExportFormat::Csv => {
            if !(rate >= 1.0 && rate < u64::MAX as f64) {
                bail!(
                    "the sample rate {rate} Hz is not a positive whole number of hertz (sigrok keeps rates in whole hertz)"
                );
            }
            let units = &first.waveform.units;
            if let Some((i, s)) = shots
                .iter()
                .enumerate()
                .find(|(_, s)| &s.waveform.units != units)
            {
                bail!(
                    "{}: shot {} is in {}, shot 1 in {units}: sigrok's CSV label line gives one unit per column, write .sr or split the capture",
                    args.capture.display(),
                    i + 1,
                    s.waveform.units
                );
            }
            let source = format!("the capture {}", args.capture.display());
            (
                tprf::export::sigrok_csv::encode_csv(
                    rate as u64,
                    &channels,
                    units,
                    &writer,
                    &source,
                )
                .into_bytes(),
                "sigrok CSV",
            )
        }
    };
    tprf::files::write_atomically(&args.output, &bytes)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    let mut out = super::stdout::stdout();
    writeln!(
        out,
        "wrote {} shots of {} points at {} as {what} to {}",
        shots.len(),
        first.waveform.volts.len(),
        rate_text(rate as u64),
        args.output.display()
    )?;
    Ok(())
}
