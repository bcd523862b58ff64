//! `tprf import sigrok-sr`: a sigrok session file (`.sr`, format version 2) into a scope capture,
//! one shot per analog channel. The session is a zip holding `version` ("2"), `metadata` (an INI
//! file: `[device 1]` with `samplerate`, `total analog` and `analogN=NAME`, N counting on from the
//! logic probes), and each analog channel's float32 little-endian samples in chunks
//! `analog-1-N-1`, `analog-1-N-2`, ... joined in chunk order. Logic data are not imported.
//!
//! The format's facts are from libsigrok's srzip output module; tprf has not been run against
//! sigrok-cli here (it is not installed), see `docs/instruments.md`.

use super::ImportError;
use super::scope_import::{ImportedChannel, ScopeImport, check_channel, unknown_instrument};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

pub const IMPORTER: &str = "sigrok-sr";
/// The most bytes any one entry of the zip may inflate to (a "zip bomb" stops here).
pub const MAX_ENTRY_BYTES: u64 = 1 << 30;

/// `[section] key=value` of an INI text (GLib key file: `#` comments, no continuation).
pub(crate) fn parse_ini(text: &str) -> Result<BTreeMap<(String, String), String>, (usize, String)> {
    let mut section = String::new();
    let mut entries = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with(';') {
            continue;
        }
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = name.to_string();
            continue;
        }
        let Some((key, value)) = line.split_once('=') else {
            return Err((
                i + 1,
                format!("{line:?} is neither [section] nor key=value"),
            ));
        };
        entries.insert(
            (section.clone(), key.trim().to_string()),
            value.trim().to_string(),
        );
    }
    Ok(entries)
}

/// A sample rate as sigrok writes it: `1 GHz`, `200 kHz`, `1.5 MHz`, or plain hertz.
pub(crate) fn parse_rate(text: &str) -> Option<f64> {
    let text = text.trim();
    let (number, scale) = [("GHz", 1e9), ("MHz", 1e6), ("kHz", 1e3), ("Hz", 1.0)]
        .iter()
        .find_map(|(unit, scale)| text.strip_suffix(unit).map(|n| (n.trim(), *scale)))
        .unwrap_or((text, 1.0));
    number
        .parse::<f64>()
        .ok()
        .map(|n| n * scale)
        .filter(|r| r.is_finite() && *r > 0.0)
}

fn read_entry<R: Read + std::io::Seek>(
    archive: &mut zip::ZipArchive<R>,
    name: &str,
    file: &Path,
) -> Result<Vec<u8>, ImportError> {
    let entry = archive
        .by_name(name)
        .map_err(|e| ImportError::at(file, format!("zip entry {name}"), e.to_string()))?;
    let mut bytes = Vec::new();
    entry
        .take(MAX_ENTRY_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| ImportError::at(file, format!("zip entry {name}"), e.to_string()))?;
    if bytes.len() as u64 > MAX_ENTRY_BYTES {
        return Err(ImportError::at(
            file,
            format!("zip entry {name}"),
            format!("inflates to more than {MAX_ENTRY_BYTES} bytes"),
        ));
    }
    Ok(bytes)
}

/// Parse a session's bytes (`file` names it in errors); `units` are the samples' units (the
/// session does not record them).
pub fn parse(bytes: &[u8], file: &Path, units: &str) -> Result<ScopeImport, ImportError> {
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| ImportError::at(file, "zip", format!("not a sigrok session (zip): {e}")))?;
    let version = read_entry(&mut archive, "version", file)?;
    if version.trim_ascii() != b"2" {
        return Err(ImportError::at(
            file,
            "zip entry version",
            format!(
                "{:?}; only session format 2 is read",
                String::from_utf8_lossy(&version)
            ),
        ));
    }
    let metadata = read_entry(&mut archive, "metadata", file)?;
    let metadata = String::from_utf8(metadata)
        .map_err(|_| ImportError::at(file, "zip entry metadata", "not UTF-8 text"))?;
    let ini = parse_ini(&metadata).map_err(|(line, m)| {
        ImportError::at(file, format!("zip entry metadata, line {line}"), m)
    })?;
    let device = "device 1";
    let get = |key: &str| ini.get(&(device.to_string(), key.to_string()));
    let place = |key: &str| format!("zip entry metadata, [{device}] {key}");
    let rate_text = get("samplerate").ok_or_else(|| {
        ImportError::at(
            file,
            place("samplerate"),
            "missing: the session has no sample rate",
        )
    })?;
    let rate = parse_rate(rate_text).ok_or_else(|| {
        ImportError::at(
            file,
            place("samplerate"),
            format!("{rate_text:?} is not a rate"),
        )
    })?;
    let analog: Vec<(usize, String)> = ini
        .iter()
        .filter(|((section, _), _)| section == device)
        .filter_map(|((_, key), name)| {
            let n = key.strip_prefix("analog")?.parse::<usize>().ok()?;
            Some((n, name.clone()))
        })
        .collect();
    if let Some(total) = get("total analog") {
        let total: usize = total.parse().map_err(|_| {
            ImportError::at(
                file,
                place("total analog"),
                format!("{total:?} is not a count"),
            )
        })?;
        if total != analog.len() {
            return Err(ImportError::at(
                file,
                place("total analog"),
                format!(
                    "says {total}, but {} analogN names are listed",
                    analog.len()
                ),
            ));
        }
    }
    if analog.is_empty() {
        return Err(ImportError::at(
            file,
            place("analogN"),
            "no analog channels (logic data are not imported)",
        ));
    }
    let names: Vec<String> = archive.file_names().map(str::to_string).collect();
    let mut channels = Vec::with_capacity(analog.len());
    for (n, name) in analog {
        // Chunks analog-1-N-K, joined in the order of K.
        let prefix = format!("analog-1-{n}-");
        let mut chunks: Vec<(u64, String)> = names
            .iter()
            .filter_map(|e| Some((e.strip_prefix(&prefix)?.parse::<u64>().ok()?, e.clone())))
            .collect();
        chunks.sort();
        if chunks.is_empty() {
            return Err(ImportError::at(
                file,
                format!("channel analog{n} ({name})"),
                format!("no {prefix}K sample chunks in the session"),
            ));
        }
        let mut values = Vec::new();
        for (_, entry) in &chunks {
            let bytes = read_entry(&mut archive, entry, file)?;
            if bytes.len() % 4 != 0 {
                return Err(ImportError::at(
                    file,
                    format!("zip entry {entry}"),
                    format!(
                        "{} bytes is not a whole number of float32 samples",
                        bytes.len()
                    ),
                ));
            }
            values.extend(
                bytes
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            );
        }
        let channel = ImportedChannel {
            name: name.clone(),
            t0_s: 0.0,
            dt_s: 1.0 / rate,
            values,
            units: units.to_string(),
            description: metadata.clone(),
        };
        check_channel(file, &format!("channel analog{n} ({name})"), &channel)?;
        channels.push(channel);
    }
    Ok(ScopeImport {
        importer: IMPORTER,
        instrument: unknown_instrument(),
        channels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn rates_as_sigrok_writes_them() {
        assert_eq!(parse_rate("1 GHz"), Some(1e9));
        assert_eq!(parse_rate("200 kHz"), Some(2e5));
        assert_eq!(parse_rate("1.5 MHz"), Some(1.5e6));
        assert_eq!(parse_rate("500"), Some(500.0));
        assert_eq!(parse_rate("fast"), None);
        assert_eq!(parse_rate("0 Hz"), None);
    }

    #[test]
    fn bytes_that_are_not_a_zip_say_so() {
        let err = parse(b"PK\x03\x04 not really", Path::new("s.sr"), "V").unwrap_err();
        assert!(
            err.to_string().contains("s.sr: zip: not a sigrok session"),
            "{err}"
        );
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = parse(&bytes, Path::new("s.sr"), "V");
        }
    }
}
