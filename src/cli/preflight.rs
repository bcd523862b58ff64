//! Checks made before a command starts its long work, so that what would fail at the end (an
//! output that cannot be written, a sensor that cannot read the scene's eye) fails at once, with
//! what to do instead.

use anyhow::{Result, bail};
use std::path::Path;
use tprf::sensor::Readout;
use tprf::sensor::preset::LoadedSensor;

/// Refuse an output path (`flag` names the option it came from) that cannot be written: its
/// folder does not exist or is not a folder, it names a folder, a FIFO, a device or a socket, or
/// the folder refuses a new file.
/// Nothing is left behind: the probe file is removed again.
pub fn writable(path: &Path, flag: &str) -> Result<()> {
    let shown = path.display();
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !folder.exists() {
        bail!(
            "{shown} ({flag}): the folder {} does not exist; create it first (mkdir -p {}) or write elsewhere",
            folder.display(),
            folder.display()
        );
    }
    if !folder.is_dir() {
        bail!("{shown} ({flag}): {} is not a folder", folder.display());
    }
    if path.is_dir() {
        bail!("{shown} ({flag}): is a folder; give a file name inside it");
    }
    // A FIFO, device or socket (or a link to one) is refused before anything opens it: opening
    // a FIFO to write blocks until something reads it.
    if let Err(e) = tprf::files::check_target(path) {
        bail!("{shown} ({flag}): {}", e.source);
    }
    let mut probe_name = std::ffi::OsString::from(".");
    probe_name.push(path.file_name().unwrap_or_default());
    probe_name.push(format!(".tprf-probe-{}", std::process::id()));
    let probe = folder.join(probe_name);
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
        }
        Err(e) => bail!(
            "{shown} ({flag}): cannot write in the folder {}: {e}",
            folder.display()
        ),
    }
    if path.exists() && std::fs::OpenOptions::new().append(true).open(path).is_err() {
        bail!("{shown} ({flag}): the file exists and cannot be written (read-only?)");
    }
    Ok(())
}

/// Refuse a sensor whose readout cannot read an eye of `pixels` pixels (`kind`: pixel or zone),
/// naming what would work instead.
pub fn sensor_fits_eye(loaded: &LoadedSensor, pixels: usize, kind: &str, eye: &str) -> Result<()> {
    if let Readout::Histogram {
        zero_offset_bins, ..
    } = &loaded.sensor.readout
    {
        let zones = zero_offset_bins.len();
        if zones != 0 && zones != pixels {
            let plural = if pixels == 1 { "" } else { "s" };
            let side = (zones as f64).sqrt().round() as usize;
            let grid = if side * side == zones {
                format!("a {side}x{side} `zone_grid`")
            } else {
                format!("a `zone_grid` of {zones} zones")
            };
            let example = if zones == 9 {
                "as in scenes/tmf8820-plane.json"
            } else {
                "as scenes/tmf8820-plane.json does for 9"
            };
            bail!(
                "{} reads {zones} zones (one zero offset per zone), but {eye} has {pixels} {kind}{plural}: use an eye with {grid} or {zones} `zones`, {example}",
                loaded.source
            );
        }
    }
    Ok(())
}
