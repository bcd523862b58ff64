//! `tprf replay PATH`: verify a recorded capture and summarise it, or re-export it through the
//! replay device into a new bundle.

use super::exit::Failure;
use anyhow::{Context, Result};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;
use tprf::capture::CaptureWriter;
use tprf::device::scope::Oscilloscope;
use tprf::open::ReplayScope;

#[derive(Args)]
pub struct ReplayArgs {
    /// The capture folder (the one holding capture.json).
    path: PathBuf,
    /// Serve every shot through the replay device and write them as a new capture here.
    #[arg(long)]
    export: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: ReplayArgs) -> Result<()> {
    let mut scope = ReplayScope::open(&args.path).map_err(|e| {
        // Data files that are missing or do not match capture.json's checksums and rows failed
        // verification; a folder without a readable capture.json is an input error.
        use tprf::capture::{CaptureError, MANIFEST_FILE};
        let kind = match &e {
            CaptureError::Corrupt { .. } => Failure::Verification,
            CaptureError::Io { path, .. } if !path.ends_with(MANIFEST_FILE) => {
                Failure::Verification
            }
            _ => Failure::Input,
        };
        super::exit::mark(e.into(), kind)
    })?;
    let manifest = scope.capture().manifest.clone();
    let mut out = super::stdout::stdout();
    if let Some(target) = &args.export {
        let channel = manifest.settings.channel;
        let mut writer = CaptureWriter::create(
            target,
            &format!("replay::{}", args.path.display()),
            manifest.instrument.clone(),
            manifest.dialect,
            manifest.settings,
            manifest.shots.len() as u32,
            manifest.simulated.clone(),
        )?;
        for _ in &manifest.shots {
            let waveform = scope
                .acquire(channel, Duration::from_secs(1))
                .context("replaying")?;
            writer.add_shot(&waveform)?;
        }
        let exported = writer.finish()?;
        writeln!(
            out,
            "exported {} shots to {}",
            exported.shots.len(),
            target.display()
        )?;
        return Ok(());
    }
    let shots: Vec<serde_json::Value> = scope
        .capture()
        .shots
        .iter()
        .map(|shot| {
            let w = &shot.waveform;
            let (mut min, mut max, mut sum, mut peak) = (f32::MAX, f32::MIN, 0f64, 0usize);
            for (i, &v) in w.volts.iter().enumerate() {
                min = min.min(v);
                if v > max {
                    max = v;
                    peak = i;
                }
                sum += f64::from(v);
            }
            serde_json::json!({
                "index": shot.record.index,
                "points": w.len(),
                "sample_rate_hz": w.sample_rate_hz(),
                "t0_s": w.t0_s,
                "min_v": min,
                "max_v": max,
                "mean_v": sum / w.len().max(1) as f64,
                "peak_time_s": w.time_s(peak),
            })
        })
        .collect();
    if args.json {
        let doc = serde_json::json!({
            "path": args.path.display().to_string(),
            "complete": manifest.complete,
            "interruption": manifest.interruption,
            "instrument": manifest.instrument,
            "resource": manifest.resource,
            "dialect": manifest.dialect,
            "shots_requested": manifest.shots_requested,
            "shots": shots,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
        return Ok(());
    }
    writeln!(out, "capture    {}", args.path.display())?;
    writeln!(
        out,
        "instrument {} via {}",
        manifest.instrument, manifest.resource
    )?;
    writeln!(
        out,
        "complete   {}{}",
        manifest.complete,
        manifest
            .interruption
            .as_deref()
            .map(|why| format!(" ({why})"))
            .unwrap_or_default()
    )?;
    writeln!(
        out,
        "shots      {} of {} requested, every checksum verified",
        manifest.shots.len(),
        manifest.shots_requested
    )?;
    for s in &shots {
        writeln!(
            out,
            "  shot {:>4}: {} points at {:.4} GS/s, {:.4} .. {:.4} V, peak at {:.3} ns",
            s["index"],
            s["points"],
            s["sample_rate_hz"].as_f64().unwrap_or(0.0) / 1e9,
            s["min_v"].as_f64().unwrap_or(0.0),
            s["max_v"].as_f64().unwrap_or(0.0),
            s["peak_time_s"].as_f64().unwrap_or(0.0) * 1e9
        )?;
    }
    Ok(())
}
