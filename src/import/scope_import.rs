//! What the scope-kind importers (sigrok CSV and `.sr`, plain CSV) produce, and writing it as a
//! capture bundle: one shot per channel, float32 samples kept as they are (`f32le`, the direct
//! formula), with the source's copy and SHA-256.

use super::{ImportError, imported};
use crate::capture::{CaptureWriter, ScopeManifest};
use crate::device::scope::{SampleEncoding, VoltsFormula, Waveform};
use crate::device::scpi::Identity;
use std::path::Path;

/// One channel of an imported scope record: an evenly sampled series of values.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedChannel {
    /// The channel's name in the source (`CH1`, a CSV header).
    pub name: String,
    pub t0_s: f64,
    pub dt_s: f64,
    pub values: Vec<f32>,
    pub units: String,
    /// The source's description of the channel (its metadata or header), kept as the shot's
    /// preamble.
    pub description: String,
}

/// A whole imported scope record.
#[derive(Debug, Clone, PartialEq)]
pub struct ScopeImport {
    /// The importer's name (`sigrok-sr`, ...).
    pub importer: &'static str,
    /// What the source says about the instrument (often nothing: then "unknown").
    pub instrument: Identity,
    pub channels: Vec<ImportedChannel>,
}

/// "unknown" in every field: what a source that names no instrument is recorded as.
pub(crate) fn unknown_instrument() -> Identity {
    Identity {
        manufacturer: "unknown".to_string(),
        model: "unknown".to_string(),
        serial: "unknown".to_string(),
        firmware: "unknown".to_string(),
    }
}

/// Write `import` as a scope capture in `dir`, with `source_bytes` (from `source`) copied in.
pub fn write_scope_import(
    dir: &Path,
    source: &Path,
    source_bytes: &[u8],
    import: &ScopeImport,
) -> Result<ScopeManifest, ImportError> {
    if import.channels.len() > usize::from(u8::MAX) {
        return Err(ImportError::at(
            source,
            "channels",
            format!(
                "{} channels; at most 255 are imported",
                import.channels.len()
            ),
        ));
    }
    let mut writer = CaptureWriter::create_imported(
        dir,
        import.instrument.clone(),
        imported(import.importer, source),
        source_bytes,
        import.channels.len() as u32,
    )?;
    for (i, channel) in import.channels.iter().enumerate() {
        let raw: Vec<u8> = channel
            .values
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let waveform = Waveform {
            channel: i as u8 + 1,
            t0_s: channel.t0_s,
            dt_s: channel.dt_s,
            volts: channel.values.clone(),
            raw,
            encoding: SampleEncoding::F32Le,
            formula: VoltsFormula::Direct,
            units: channel.units.clone(),
            preamble_text: channel.description.clone(),
        };
        writer.add_named_shot(&waveform, Some(channel.name.clone()))?;
    }
    Ok(writer.finish()?)
}

/// The checks every importer's channel must pass: values, finite and not too many, and a
/// usable time axis. `place` names the channel in errors.
pub(crate) fn check_channel(
    file: &Path,
    place: &str,
    channel: &ImportedChannel,
) -> Result<(), ImportError> {
    use crate::device::scope::MAX_POINTS;
    if channel.values.is_empty() {
        return Err(ImportError::at(file, place, "no samples"));
    }
    if channel.values.len() > MAX_POINTS {
        return Err(ImportError::at(
            file,
            place,
            format!("{} samples, more than {MAX_POINTS}", channel.values.len()),
        ));
    }
    if !(channel.dt_s.is_finite() && channel.dt_s > 0.0 && channel.t0_s.is_finite()) {
        return Err(ImportError::at(
            file,
            place,
            format!(
                "time axis t0 {} s, interval {} s is not usable",
                channel.t0_s, channel.dt_s
            ),
        ));
    }
    if let Some(i) = channel.values.iter().position(|v| !v.is_finite()) {
        return Err(ImportError::at(
            file,
            format!("{place}, sample {i}"),
            format!("{} is not a finite value", channel.values[i]),
        ));
    }
    Ok(())
}
