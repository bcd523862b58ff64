//! Reading a capture back: the manifest parsed strictly, every data file checked against its
//! SHA-256, the raw bytes decoded and compared with the CSV row by row.

use super::manifest::{FORMAT_NAME, FORMAT_VERSION, Manifest, ShotRecord, shot_file_names};
use super::{CaptureError, MANIFEST_FILE, sha256_hex};
use crate::device::scope::{MAX_POINTS, Preamble, Waveform};
use crate::json_file;
use std::path::{Path, PathBuf};

/// One shot as recorded.
#[derive(Debug, Clone)]
pub struct Shot {
    pub record: ShotRecord,
    pub waveform: Waveform,
}

/// A whole capture, every file verified.
#[derive(Debug, Clone)]
pub struct Capture {
    pub dir: PathBuf,
    pub manifest: Manifest,
    pub shots: Vec<Shot>,
}

/// Parse and check `capture.json`'s bytes; `path` names it in errors.
pub fn parse_manifest(bytes: &[u8], path: &Path) -> Result<Manifest, CaptureError> {
    let corrupt = |problem: String| CaptureError::Corrupt {
        path: path.to_path_buf(),
        problem,
    };
    let manifest: Manifest = json_file::parse_bytes(path, bytes).map_err(CaptureError::Manifest)?;
    if manifest.format != FORMAT_NAME || manifest.format_version != FORMAT_VERSION {
        return Err(corrupt(format!(
            "format {:?} version {} is not {FORMAT_NAME:?} version {FORMAT_VERSION}",
            manifest.format, manifest.format_version
        )));
    }
    if manifest.complete && manifest.shots.len() as u64 != u64::from(manifest.shots_requested) {
        return Err(corrupt(format!(
            "says complete with {} of {} shots",
            manifest.shots.len(),
            manifest.shots_requested
        )));
    }
    for (i, shot) in manifest.shots.iter().enumerate() {
        let index = i as u32 + 1;
        // Names are fixed by the index: a manifest cannot point outside its folder.
        let (csv, bin) = shot_file_names(index);
        if shot.index != index || shot.csv != csv || shot.bin != bin {
            return Err(corrupt(format!(
                "shot {} is listed as index {} with files {:?} and {:?}; expected {csv} and {bin}",
                i + 1,
                shot.index,
                shot.csv,
                shot.bin
            )));
        }
        if shot.points == 0 || shot.points > MAX_POINTS {
            return Err(corrupt(format!("shot {index}: {} points", shot.points)));
        }
        if !(shot.dt_s.is_finite() && shot.dt_s > 0.0 && shot.t0_s.is_finite()) {
            return Err(corrupt(format!(
                "shot {index}: time axis t0_s {} dt_s {} is not usable",
                shot.t0_s, shot.dt_s
            )));
        }
    }
    Ok(manifest)
}

/// Parse a `t_s,value_v` CSV; errors give the line.
pub fn parse_waveform_csv(bytes: &[u8], path: &Path) -> Result<(Vec<f64>, Vec<f32>), CaptureError> {
    let corrupt = |line: usize, problem: String| CaptureError::Corrupt {
        path: path.to_path_buf(),
        problem: format!("line {line}: {problem}"),
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        corrupt(line, "not UTF-8 text".to_string())
    })?;
    let mut lines = text.lines();
    match lines.next() {
        Some("t_s,value_v") => {}
        other => {
            return Err(corrupt(
                1,
                format!("header {:?}, expected \"t_s,value_v\"", other.unwrap_or("")),
            ));
        }
    }
    let mut times = Vec::new();
    let mut values = Vec::new();
    for (i, line) in lines.enumerate() {
        let number = i + 2;
        let Some((t, v)) = line.split_once(',') else {
            return Err(corrupt(number, format!("{line:?} is not two columns")));
        };
        let t: f64 = t
            .parse()
            .map_err(|_| corrupt(number, format!("t_s {t:?} is not a number")))?;
        let v: f32 = v
            .parse()
            .map_err(|_| corrupt(number, format!("value_v {v:?} is not a number")))?;
        times.push(t);
        values.push(v);
    }
    Ok((times, values))
}

fn read(path: &Path) -> Result<Vec<u8>, CaptureError> {
    std::fs::read(path).map_err(|source| CaptureError::Io {
        path: path.to_path_buf(),
        action: "reading",
        source,
    })
}

fn check_sha(path: &Path, bytes: &[u8], expected: &str) -> Result<(), CaptureError> {
    let actual = sha256_hex(bytes);
    if actual != expected {
        return Err(CaptureError::Corrupt {
            path: path.to_path_buf(),
            problem: format!(
                "SHA-256 is {actual}, capture.json records {expected}: the file was changed or damaged"
            ),
        });
    }
    Ok(())
}

/// Read and verify the capture in `dir`.
pub fn read_capture(dir: &Path) -> Result<Capture, CaptureError> {
    let manifest_path = dir.join(MANIFEST_FILE);
    let manifest = parse_manifest(&read(&manifest_path)?, &manifest_path)?;
    let mut shots = Vec::with_capacity(manifest.shots.len());
    for record in &manifest.shots {
        let bin_path = dir.join(&record.bin);
        let raw = read(&bin_path)?;
        check_sha(&bin_path, &raw, &record.bin_sha256)?;
        let csv_path = dir.join(&record.csv);
        let csv = read(&csv_path)?;
        check_sha(&csv_path, &csv, &record.csv_sha256)?;
        let width = record.encoding.bytes_per_sample();
        if raw.len() != record.points * width {
            return Err(CaptureError::Corrupt {
                path: bin_path,
                problem: format!(
                    "{} bytes, but {} points of {width} bytes were recorded",
                    raw.len(),
                    record.points
                ),
            });
        }
        let preamble = Preamble {
            points: record.points,
            encoding: record.encoding,
            t0_s: record.t0_s,
            dt_s: record.dt_s,
            formula: record.formula,
            units: record.units.clone(),
            text: record.preamble.clone(),
        };
        let waveform = Waveform::from_raw(record.channel, &preamble, raw).map_err(|problem| {
            CaptureError::Corrupt {
                path: bin_path.clone(),
                problem,
            }
        })?;
        let (times, values) = parse_waveform_csv(&csv, &csv_path)?;
        if values.len() != waveform.len() {
            return Err(CaptureError::Corrupt {
                path: csv_path,
                problem: format!("{} rows, {} points recorded", values.len(), waveform.len()),
            });
        }
        for (i, (&t, &v)) in times.iter().zip(&values).enumerate() {
            if t != waveform.time_s(i) || v.to_bits() != waveform.volts[i].to_bits() {
                return Err(CaptureError::Corrupt {
                    path: csv_path,
                    problem: format!(
                        "line {}: ({t:e}, {v}) disagrees with the raw bytes ({:e}, {})",
                        i + 2,
                        waveform.time_s(i),
                        waveform.volts[i]
                    ),
                });
            }
        }
        shots.push(Shot {
            record: record.clone(),
            waveform,
        });
    }
    Ok(Capture {
        dir: dir.to_path_buf(),
        manifest,
        shots,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_csv_error_names_the_line() {
        let path = Path::new("w.csv");
        let err = parse_waveform_csv(b"t_s,value_v\n1e-9,0.5\n2e-9,x\n", path).unwrap_err();
        assert!(err.to_string().contains("line 3") && err.to_string().contains("value_v"));
        let err = parse_waveform_csv(b"time,volts\n", path).unwrap_err();
        assert!(err.to_string().contains("line 1"));
        let err = parse_waveform_csv(b"t_s,value_v\n1\xff\n", path).unwrap_err();
        assert!(err.to_string().contains("line 2"), "{err}");
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_the_parsers(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = parse_manifest(&bytes, Path::new("capture.json"));
            let _ = parse_waveform_csv(&bytes, Path::new("w.csv"));
        }

        #[test]
        fn arbitrary_csv_like_text_never_panics(text in "t_s,value_v\n([-0-9.e,]{0,20}\n){0,8}") {
            let _ = parse_waveform_csv(text.as_bytes(), Path::new("w.csv"));
        }
    }
}
