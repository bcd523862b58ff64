//! `tprf replay PATH`: verify a capture of either kind and summarise it, or re-export a recorded
//! scope capture through the replay device into a new bundle.

use super::exit::Failure;
use anyhow::{Context, Result};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tprf::capture::{
    BinWidth, Capture, CaptureData, CaptureError, CaptureWriter, HistogramCapture,
    HistogramManifest, Imported, MANIFEST_FILE, Manifest, ScopeManifest, Shot, read_capture,
};
use tprf::device::scope::Oscilloscope;
use tprf::files::InputError;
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
    /// Accept a capture that stopped early or holds no shots: summarise (or export) it and exit
    /// 0. Without it such a capture is verified and summarised, then exits 5.
    #[arg(long)]
    accept_incomplete: bool,
}

pub fn run(args: ReplayArgs) -> Result<()> {
    if let Some(target) = &args.export {
        return export(&args.path, target, args.accept_incomplete);
    }
    let capture = read_capture(&args.path).map_err(capture_failure)?;
    report_strays(&args.path, &capture);
    {
        let mut out = super::stdout::stdout();
        match (&capture.manifest, &capture.data) {
            (Manifest::Scope(manifest), CaptureData::Scope(shots)) => {
                summarise_scope(&mut out, &args, &capture, manifest, shots)?
            }
            (Manifest::Histogram(manifest), CaptureData::Histogram(data)) => {
                summarise_histogram(&mut out, &args, &capture, manifest, data)?
            }
            _ => unreachable!("read_capture returns data of its manifest's kind"),
        }
        out.flush()?;
    }
    refuse_incomplete(&args.path, &capture.manifest, args.accept_incomplete)
}

/// How a capture that does not read counts: data files that are missing, do not match
/// capture.json's checksums and rows, are links or are larger than recorded failed
/// verification; a folder without a readable capture.json is an input error.
fn capture_failure(e: CaptureError) -> anyhow::Error {
    let kind = match &e {
        CaptureError::Corrupt { .. } => Failure::Verification,
        CaptureError::Io { path, .. } if !path.ends_with(MANIFEST_FILE) => Failure::Verification,
        CaptureError::Input(input) => match input {
            // A bundle that reaches outside itself, or claims less than it holds, is not the
            // capture it says it is.
            InputError::Link { .. } | InputError::Oversized { .. } => Failure::Verification,
            other if !other.path().ends_with(MANIFEST_FILE) => Failure::Verification,
            _ => Failure::Input,
        },
        _ => Failure::Input,
    };
    super::exit::mark(e.into(), kind)
}

/// Say on standard error which files of the folder the manifest does not list (they were not
/// verified) and which are temporary files a stopped writer left behind.
fn report_strays(path: &Path, capture: &Capture) {
    for name in &capture.unlisted_files {
        eprintln!(
            "warning: {}: not listed in {MANIFEST_FILE} and not verified (a shot written when the capture stopped, or a file added since)",
            path.join(name).display()
        );
    }
    for name in &capture.temporary_files {
        eprintln!(
            "warning: {}: a temporary file left behind by a writer that was stopped; not part of the capture",
            path.join(name).display()
        );
    }
}

/// Fail with code 5 for a capture that stopped early or holds nothing, unless accepted: every
/// file present verified, but a script must not take it for the whole measurement.
fn refuse_incomplete(path: &Path, manifest: &Manifest, accept: bool) -> Result<()> {
    let (held, requested, unit) = match manifest {
        Manifest::Scope(m) => (m.shots.len(), Some(m.shots_requested), "shots"),
        Manifest::Histogram(m) => (m.frames.len(), m.frames_requested, "frames"),
    };
    if accept || (manifest.complete() && held > 0) {
        return Ok(());
    }
    let of = requested
        .map(|r| format!(" of {r} requested"))
        .unwrap_or_default();
    let why = manifest
        .interruption()
        .map(|w| format!(" ({w})"))
        .unwrap_or_default();
    let what = if held == 0 {
        format!("the capture holds no {unit} ({held}{of}){why}")
    } else {
        format!("the capture is incomplete: {held}{of} {unit}{why}")
    };
    Err(super::exit::mark(
        anyhow::anyhow!(
            "{}: {what}; pass --accept-incomplete to accept it",
            path.display()
        ),
        Failure::Incomplete,
    ))
}

/// Serve every shot through the replay device into a new bundle (recorded scope captures only).
/// An interrupted capture stays one: the export keeps the shots requested, `complete: false`
/// and the reason.
fn export(path: &Path, target: &Path, accept_incomplete: bool) -> Result<()> {
    let mut scope = ReplayScope::open(path).map_err(capture_failure)?;
    report_strays(path, scope.capture());
    refuse_incomplete(path, &scope.capture().manifest, accept_incomplete)?;
    let (dialect, settings) = scope.recorded_as();
    let manifest = scope
        .capture()
        .scope_manifest()
        .expect("the replay device serves scope captures only")
        .clone();
    let mut writer = CaptureWriter::create(
        target,
        &format!("replay::{}", path.display()),
        manifest.instrument.clone(),
        dialect,
        settings,
        manifest.shots_requested,
        manifest.simulated.clone(),
    )?;
    for _ in &manifest.shots {
        let waveform = scope
            .acquire(settings.channel, Duration::from_secs(1))
            .context("replaying")?;
        writer.add_shot(&waveform)?;
    }
    let exported = if manifest.complete {
        writer.finish()?
    } else {
        let why = manifest
            .interruption
            .as_deref()
            .unwrap_or("the capture replayed was incomplete and does not say why");
        writer.abandon(why)?
    };
    let mut out = super::stdout::stdout();
    writeln!(
        out,
        "exported {} shots to {}",
        exported.shots.len(),
        target.display()
    )?;
    Ok(())
}

fn summarise_scope(
    out: &mut impl Write,
    args: &ReplayArgs,
    capture: &Capture,
    manifest: &ScopeManifest,
    recorded: &[Shot],
) -> Result<()> {
    let shots: Vec<serde_json::Value> = recorded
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
        let mut doc = serde_json::json!({
            "path": args.path.display().to_string(),
            "complete": manifest.complete,
            "interruption": manifest.interruption,
            "instrument": manifest.instrument,
            "resource": manifest.resource,
            "dialect": manifest.dialect,
            "shots_requested": manifest.shots_requested,
            "shots": shots,
            "unlisted_files": capture.unlisted_files,
            "temporary_files": capture.temporary_files,
        });
        if let Some(imported) = &manifest.imported {
            doc["imported"] = serde_json::to_value(imported)?;
        }
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
        return Ok(());
    }
    writeln!(out, "capture    {}", args.path.display())?;
    match &manifest.imported {
        Some(imported) => writeln!(out, "{}", imported_line(imported))?,
        None => writeln!(
            out,
            "instrument {} via {}",
            manifest.instrument, manifest.resource
        )?,
    }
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

fn imported_line(imported: &Imported) -> String {
    format!(
        "imported   {} by {} (SHA-256 {}, {} bytes, copy kept as {})",
        imported.source,
        imported.importer,
        imported.source_sha256,
        imported.source_bytes,
        imported.source_copy
    )
}

/// Total counts and peak bin of each frame (over all zones), its temperature and parameters.
fn summarise_histogram(
    out: &mut impl Write,
    args: &ReplayArgs,
    capture: &Capture,
    manifest: &HistogramManifest,
    data: &HistogramCapture,
) -> Result<()> {
    let frames: Vec<serde_json::Value> = data
        .frames
        .iter()
        .map(|f| {
            let bins = manifest.bins;
            let summed: Vec<f64> = (0..bins)
                .map(|b| f.zones.iter().map(|z| z[b]).sum())
                .collect();
            let peak = (0..bins).fold(0, |best, b| if summed[b] > summed[best] { b } else { best });
            serde_json::json!({
                "index": f.index,
                "total_counts": summed.iter().sum::<f64>(),
                "peak_bin": peak,
                "temperature_c": f.temperature_c,
                "on_chip_results": f.on_chip.len(),
                "pose": f.parameters.pose.is_some(),
                "values": f.parameters.values,
            })
        })
        .collect();
    let bin_width = match manifest.bin_width {
        BinWidth::Reported { seconds } => format!("{:.3} ps (reported)", seconds * 1e12),
        BinWidth::Uncalibrated => "uncalibrated".to_string(),
    };
    if args.json {
        let doc = serde_json::json!({
            "path": args.path.display().to_string(),
            "kind": "histogram",
            "complete": manifest.complete,
            "interruption": manifest.interruption,
            "resource": manifest.resource,
            "imported": manifest.imported,
            "sensor_model": manifest.sensor_model,
            "bins": manifest.bins,
            "bin_width": manifest.bin_width,
            "zones": manifest.zones,
            "zone_grid": manifest.zone_grid,
            "reference": manifest.reference,
            "gaps": manifest.gaps.iter().map(|g| serde_json::json!({
                "after_frame": g.after_frame,
                "source_position": g.source_position,
                "problem": g.problem,
            })).collect::<Vec<_>>(),
            "frames": frames,
            "unlisted_files": capture.unlisted_files,
            "temporary_files": capture.temporary_files,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
        return Ok(());
    }
    writeln!(out, "capture    {}", args.path.display())?;
    match &manifest.imported {
        Some(imported) => writeln!(out, "{}", imported_line(imported))?,
        None => writeln!(out, "source     {}", manifest.resource)?,
    }
    writeln!(
        out,
        "sensor     {}: {} zones{}, {} bins of {bin_width}{}",
        manifest.sensor_model,
        manifest.zones,
        manifest
            .zone_grid
            .map(|[r, c]| format!(" ({r} x {c})"))
            .unwrap_or_default(),
        manifest.bins,
        if manifest.reference {
            ", with the optical reference"
        } else {
            ""
        }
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
        "frames     {}{}, every checksum verified",
        manifest.frames.len(),
        manifest
            .frames_requested
            .map(|r| format!(" of {r} requested"))
            .unwrap_or_default()
    )?;
    writeln!(out, "gaps       {}", manifest.gaps.len())?;
    for g in &manifest.gaps {
        writeln!(
            out,
            "  gap after frame {} ({}): {}",
            g.after_frame, g.source_position, g.problem
        )?;
    }
    for f in &frames {
        let values = f["values"]
            .as_object()
            .map(|v| {
                v.iter()
                    .map(|(k, x)| format!(" {k}={x}"))
                    .collect::<String>()
            })
            .unwrap_or_default();
        writeln!(
            out,
            "  frame {:>4}: {} counts, peak at bin {}, {}{}{}",
            f["index"].as_u64().unwrap_or(0),
            f["total_counts"].as_f64().unwrap_or(0.0),
            f["peak_bin"],
            f["temperature_c"]
                .as_f64()
                .map(|t| format!("{t} C"))
                .unwrap_or_else(|| "no temperature".to_string()),
            if f["pose"] == true { ", posed" } else { "" },
            values
        )?;
    }
    Ok(())
}
