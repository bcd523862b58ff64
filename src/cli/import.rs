//! `tprf import KIND SOURCE -o captures/NAME`: turn a measurement made with another tool into a
//! capture bundle (histogram kind for the TMF882x formats, scope kind for sigrok and plain CSV).

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::PathBuf;
use tprf::capture::{BinWidth, HistogramSummary, ScopeManifest};
use tprf::import::{ams_text, plain_csv, read_source, sigrok_csv, sigrok_sr, tmf8820_json};

#[derive(Clone, Copy, ValueEnum)]
pub enum Kind {
    /// Robot-rig JSON records of the TMF8820 (hists 9x128, reference_hist, pose, distances).
    Tmf8820Json,
    /// A log of the ams TMF882x Arduino driver's text stream (#Raw and #Obj lines).
    AmsText,
    /// sigrok-cli's CSV output of analog channels.
    SigrokCsv,
    /// A sigrok session file (.sr, format 2), analog channels.
    SigrokSr,
    /// A plain CSV of time (s) and value, header optional.
    Csv,
}

impl Kind {
    fn is_histogram(self) -> bool {
        matches!(self, Kind::Tmf8820Json | Kind::AmsText)
    }
}

#[derive(Args)]
pub struct ImportArgs {
    kind: Kind,
    /// The file to import (a regular file).
    source: PathBuf,
    /// The capture folder to create.
    #[arg(short, long)]
    output: PathBuf,
    /// Histogram kinds: the bin width in picoseconds, when known (else "uncalibrated").
    #[arg(long)]
    bin_width_ps: Option<f64>,
    /// Scope kinds: the values' units where the source does not say (sigrok sessions, plain CSV).
    #[arg(long, default_value = "V")]
    units: String,
}

pub fn run(args: ImportArgs) -> Result<()> {
    let bin_width = match args.bin_width_ps {
        Some(_) if !args.kind.is_histogram() => {
            bail!("--bin-width-ps is for histogram sources (tmf8820-json, ams-text)")
        }
        Some(ps) if !(ps.is_finite() && ps > 0.0) => {
            bail!("--bin-width-ps {ps} is not a positive number of picoseconds")
        }
        // Divided, not multiplied by 1e-12: 92 ps gives the double nearest 92e-12.
        Some(ps) => BinWidth::Reported { seconds: ps / 1e12 },
        None => BinWidth::Uncalibrated,
    };
    let mut out = super::stdout::stdout();
    let (source, dir) = (&args.source, &args.output);
    match args.kind {
        Kind::Tmf8820Json => {
            let manifest = tmf8820_json::import(source, dir, bin_width)?;
            writeln!(out, "{}", histogram_line(&manifest, source, dir))?;
        }
        Kind::AmsText => {
            let (manifest, log) = ams_text::import(source, dir, bin_width)?;
            writeln!(
                out,
                "{}; {} gaps (refused frames or partial ones, lines kept), {} other lines skipped",
                histogram_line(&manifest, source, dir),
                manifest.gaps,
                log.skipped_lines
            )?;
        }
        kind => {
            let bytes = read_source(source)?;
            let import = match kind {
                Kind::SigrokCsv => sigrok_csv::parse(&bytes, source, &args.units)?,
                Kind::SigrokSr => sigrok_sr::parse(&bytes, source, &args.units)?,
                _ => plain_csv::parse(&bytes, source, &args.units)?,
            };
            let manifest = tprf::import::write_scope_import(dir, source, &bytes, &import)?;
            writeln!(out, "{}", scope_line(&manifest, source, dir))?;
        }
    }
    Ok(())
}

fn histogram_line(m: &HistogramSummary, source: &std::path::Path, dir: &std::path::Path) -> String {
    let width = match m.bin_width {
        BinWidth::Reported { seconds } => format!("{:.3} ps", seconds * 1e12),
        BinWidth::Uncalibrated => "uncalibrated".to_string(),
    };
    format!(
        "imported {} frames of {} zones x {} bins (bin width {width}) from {} into {}",
        m.frames,
        m.zones,
        m.bins,
        source.display(),
        dir.display()
    )
}

fn scope_line(m: &ScopeManifest, source: &std::path::Path, dir: &std::path::Path) -> String {
    let first = m.shots.first();
    format!(
        "imported {} shots ({} points at {:.6} GS/s in the first) from {} into {}",
        m.shots.len(),
        first.map_or(0, |s| s.points),
        first.map_or(0.0, |s| s.sample_rate_hz / 1e9),
        source.display(),
        dir.display()
    )
}
