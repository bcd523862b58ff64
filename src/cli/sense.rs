//! `tprf sense TPRF_FILE --sensor PRESET_OR_FILE -o measurement.csv`: run a rendered TPRF through
//! a sensor model and write what the sensor reports, with a JSON sidecar of units and settings.

use anyhow::{Context, Result, bail};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};
use tprf::sensor::measurement::Channels;
use tprf::sensor::preset::LoadedSensor;
use tprf::sensor::{Measurement, load_sensor};

#[derive(Args)]
pub struct SenseArgs {
    /// A TPRF written by `tprf render -o x.json`.
    tprf: PathBuf,
    /// A preset name (scope-photodiode, tmf8820, cw-tof, gated) or a sensor JSON file.
    #[arg(long)]
    sensor: String,
    /// Output CSV (`-` for stdout); a sidecar `<name>.sensor.json` records units and settings.
    #[arg(short, long)]
    output: PathBuf,
    /// Noise seed (overrides the sensor file's).
    #[arg(long)]
    seed: Option<u64>,
    /// Shots averaged (overrides the sensor file's).
    #[arg(long)]
    shots: Option<u64>,
}

/// Load a sensor and apply the command-line overrides.
pub fn load(name: &str, seed: Option<u64>, shots: Option<u64>) -> Result<LoadedSensor> {
    let mut loaded = load_sensor(name)?;
    if let Some(seed) = seed {
        loaded.sensor.noise.seed = seed;
    }
    if let Some(shots) = shots {
        if shots == 0 {
            bail!("--shots must be at least 1");
        }
        loaded.sensor.noise.shots = shots;
    }
    Ok(loaded)
}

/// The CSV: one row per pixel and channel, `pixel,channel,t_start_s,value,expected` for timed
/// channels, `pixel,channel,name,value,expected` for named ones; units in the header names.
pub fn write_measurement_csv(m: &Measurement, mut out: impl Write) -> std::io::Result<()> {
    let unit = m.unit;
    let kind = &m.pixel_kind;
    match &m.channels {
        Channels::Timed { start_s, width_s } => {
            writeln!(out, "{kind},channel,t_start_s,value_{unit},expected_{unit}")?;
            for (p, (vals, exp)) in m.values.iter().zip(&m.expected).enumerate() {
                for (i, (v, e)) in vals.iter().zip(exp).enumerate() {
                    writeln!(
                        out,
                        "{p},{i},{:.6e},{v:.9e},{e:.9e}",
                        start_s + width_s * i as f64
                    )?;
                }
            }
        }
        Channels::Named(names) => {
            writeln!(out, "{kind},channel,name,value_{unit},expected_{unit}")?;
            for (p, (vals, exp)) in m.values.iter().zip(&m.expected).enumerate() {
                for (i, ((v, e), name)) in vals.iter().zip(exp).zip(names).enumerate() {
                    writeln!(out, "{p},{i},{name},{v:.9e},{e:.9e}")?;
                }
            }
        }
    }
    Ok(())
}

/// The sidecar: units, the sensor's file text as used (with overrides), the input, CW estimates.
pub fn sidecar(m: &Measurement, loaded: &LoadedSensor, input: &str) -> serde_json::Value {
    let settings: serde_json::Value =
        serde_json::from_str(&loaded.text).unwrap_or(serde_json::Value::Null);
    let cw = m.cw.as_ref().map(|v| {
        v.iter()
            .map(|e| {
                serde_json::json!({ "phase_rad": e.phase_rad, "amplitude": e.amplitude,
                                          "offset": e.offset, "depth_m": e.depth_m })
            })
            .collect::<Vec<_>>()
    });
    serde_json::json!({
        "tool": "tprf",
        "tool_version": env!("CARGO_PKG_VERSION"),
        "input": input,
        "sensor": loaded.source,
        "description": loaded.sensor.description,
        "units": { "value": m.unit, "time": "s",
                   "note": "value: noisy, averaged over the shots; expected: the noise-free mean (before ADC rounding for a scope)" },
        "noise": { "seed": loaded.sensor.noise.seed, "shots": loaded.sensor.noise.shots },
        "pixels": m.values.len(),
        "channels": m.channel_count(),
        "cw_estimates": cw,
        "sensor_settings": settings,
    })
}

/// Write the CSV (or stdout for `-`) and the sidecar beside it.
pub fn write_outputs(
    m: &Measurement,
    loaded: &LoadedSensor,
    input: &str,
    output: &Path,
) -> Result<()> {
    let meta = sidecar(m, loaded, input);
    if output == Path::new("-") {
        let mut out = super::stdout::stdout();
        write_measurement_csv(m, &mut out)?;
        return Ok(());
    }
    // Both files through the one atomic writer, renamed into place only once both are whole:
    // a write that fails (a full disk) leaves the old pair as it was and no temporary file.
    let side = output.with_extension("sensor.json");
    let mut file = tprf::files::AtomicFile::create(output)?;
    write_measurement_csv(m, &mut file)
        .with_context(|| format!("{}: writing", output.display()))?;
    let mut sidecar = tprf::files::AtomicFile::create(&side)?;
    sidecar
        .write_all((serde_json::to_string_pretty(&meta)? + "\n").as_bytes())
        .with_context(|| format!("{}: writing", side.display()))?;
    file.commit()?;
    sidecar.commit()?;
    eprintln!("written    {} and {}", output.display(), side.display());
    Ok(())
}

pub fn run(args: SenseArgs) -> Result<()> {
    if args.output != Path::new("-") {
        super::preflight::writable(&args.output, "-o")?;
        super::preflight::writable(&args.output.with_extension("sensor.json"), "-o's sidecar")?;
    }
    let loaded = load(&args.sensor, args.seed, args.shots)?;
    let tprf = tprf::output::read_tprf_json(&args.tprf)?;
    super::preflight::sensor_fits_eye(
        &loaded,
        tprf.pixels.count(),
        tprf.pixels.kind,
        &args.tprf.display().to_string(),
    )?;
    let m = loaded.sensor.sense(&tprf)?;
    write_outputs(&m, &loaded, &args.tprf.display().to_string(), &args.output)
}
