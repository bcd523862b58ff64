//! A sigrok session file (`.sr`, session format 2), analog channels only: a zip holding
//! `version` (the text `2`), `metadata` (an INI text: `[global]` with the writer's version,
//! `[device 1]` with `samplerate`, `total analog` and `analogN=NAME` for N from 1) and each
//! channel's samples as float32 little-endian in chunks `analog-1-N-K`, K from 1. The layout is
//! the one sigrok-cli 0.5.2 (libsigrok's srzip module) writes for its demo device's analog
//! channels, deflated as it does; `tprf import sigrok-sr` reads it back.
//!
//! Pure: the session's bytes are built in memory from the samples.

use std::io::{Cursor, Write};
use zip::write::SimpleFileOptions;

/// Samples per chunk entry: libsigrok reads any chunk length; 1 M samples keeps each entry at
/// 4 MB.
pub const CHUNK_SAMPLES: usize = 1 << 20;

/// One analog channel of a session.
#[derive(Debug, Clone, Copy)]
pub struct AnalogChannel<'a> {
    pub name: &'a str,
    pub samples: &'a [f32],
}

#[derive(Debug, thiserror::Error)]
pub enum SrExportError {
    #[error(
        "the sample rate {0} Hz is not a positive whole number of hertz below 2^64 (sigrok keeps rates in whole hertz)"
    )]
    BadRate(f64),
    #[error("there are no channels to write")]
    NoChannels,
    #[error("the channel name {0:?} cannot be an INI value (it holds a line break or is empty)")]
    BadName(String),
    #[error("writing the zip failed: {0}")]
    Zip(#[from] zip::result::ZipError),
    #[error("writing the zip failed: {0}")]
    Io(#[from] std::io::Error),
}

/// A rate as sigrok's metadata writes it: the largest of GHz, MHz, kHz that divides it, else
/// plain hertz (`1 GHz`, `200 kHz`, `6250000000 Hz`).
pub fn rate_text(hz: u64) -> String {
    for (unit, scale) in [
        ("GHz", 1_000_000_000u64),
        ("MHz", 1_000_000),
        ("kHz", 1_000),
    ] {
        if hz >= scale && hz % scale == 0 {
            return format!("{} {unit}", hz / scale);
        }
    }
    format!("{hz} Hz")
}

/// The session's bytes. `sample_rate_hz` must be a whole number of hertz (sigrok stores
/// rates as integers); callers round and say so.
pub fn encode_session(
    sample_rate_hz: f64,
    channels: &[AnalogChannel<'_>],
    writer: &str,
) -> Result<Vec<u8>, SrExportError> {
    if !(1.0..1.8e19).contains(&sample_rate_hz) || sample_rate_hz.fract() != 0.0 {
        return Err(SrExportError::BadRate(sample_rate_hz));
    }
    if channels.is_empty() {
        return Err(SrExportError::NoChannels);
    }
    let mut metadata = format!(
        "[global]\nsigrok version={writer}\n\n[device 1]\nsamplerate={}\ntotal analog={}\n",
        rate_text(sample_rate_hz as u64),
        channels.len()
    );
    for (i, channel) in channels.iter().enumerate() {
        if channel.name.is_empty() || channel.name.contains(['\n', '\r']) {
            return Err(SrExportError::BadName(channel.name.to_string()));
        }
        metadata.push_str(&format!("analog{}={}\n", i + 1, channel.name));
    }
    let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    zip.start_file("version", options)?;
    zip.write_all(b"2")?;
    zip.start_file("metadata", options)?;
    zip.write_all(metadata.as_bytes())?;
    for (i, channel) in channels.iter().enumerate() {
        for (k, chunk) in channel.samples.chunks(CHUNK_SAMPLES).enumerate() {
            zip.start_file(format!("analog-1-{}-{}", i + 1, k + 1), options)?;
            let bytes: Vec<u8> = chunk.iter().flat_map(|v| v.to_le_bytes()).collect();
            zip.write_all(&bytes)?;
        }
    }
    Ok(zip.finish()?.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::import::sigrok_sr::parse;
    use std::path::Path;

    #[test]
    fn rates_are_written_as_sigrok_writes_them() {
        assert_eq!(rate_text(1_000_000_000), "1 GHz");
        assert_eq!(rate_text(200_000), "200 kHz");
        assert_eq!(rate_text(6_250_000_000), "6250 MHz");
        assert_eq!(rate_text(1_234), "1234 Hz");
    }

    #[test]
    fn the_importer_reads_back_every_sample_and_the_rate() {
        let a: Vec<f32> = (0..3000).map(|i| (i as f32 * 0.01).sin() * 1e-3).collect();
        let b: Vec<f32> = (0..3000).map(|i| -(i as f32)).collect();
        let bytes = encode_session(
            1e9,
            &[
                AnalogChannel {
                    name: "CH1 shot 1",
                    samples: &a,
                },
                AnalogChannel {
                    name: "CH1 shot 2",
                    samples: &b,
                },
            ],
            "tprf test",
        )
        .unwrap();
        let back = parse(&bytes, Path::new("t.sr"), "V").unwrap();
        assert_eq!(back.channels.len(), 2);
        assert_eq!(back.channels[0].values, a);
        assert_eq!(back.channels[1].values, b);
        assert_eq!(back.channels[1].name, "CH1 shot 2");
        assert!(
            (back.channels[0].dt_s - 1e-9).abs() < 1e-21,
            "{}",
            back.channels[0].dt_s
        );
    }

    #[test]
    fn impossible_sessions_are_refused() {
        let one = [AnalogChannel {
            name: "a",
            samples: &[1.0],
        }];
        assert!(matches!(
            encode_session(0.5, &one, "t"),
            Err(SrExportError::BadRate(_))
        ));
        assert!(matches!(
            encode_session(1.5e3 + 0.5, &one, "t"),
            Err(SrExportError::BadRate(_))
        ));
        assert!(matches!(
            encode_session(1e3, &[], "t"),
            Err(SrExportError::NoChannels)
        ));
        let bad = [AnalogChannel {
            name: "a\nb",
            samples: &[1.0],
        }];
        assert!(matches!(
            encode_session(1e3, &bad, "t"),
            Err(SrExportError::BadName(_))
        ));
    }
}
