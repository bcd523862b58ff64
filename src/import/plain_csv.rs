//! `tprf import csv`: a plain CSV of time (seconds) and value, one sample per row, an optional
//! header row, into a one-shot scope capture. Refused: no samples, a time that does not
//! increase, spacing that is not even (beyond [`SPACING_TOLERANCE`] of the mean step), a value
//! or time that is not a finite number. Values are kept as float32, like the scope kind's other
//! imports (the source's full text stays in the bundle's copy).

use super::ImportError;
use super::scope_import::{ImportedChannel, ScopeImport, check_channel, unknown_instrument};
use std::path::Path;

pub const IMPORTER: &str = "csv";

/// How far a sample's time may be from the even grid `t0 + i * dt`, as a fraction of `dt`
/// (times printed with a few digits stay well within it).
pub const SPACING_TOLERANCE: f64 = 1e-3;

/// Parse a time,value CSV (`file` names it in errors); `units` are the values' units.
pub fn parse(bytes: &[u8], file: &Path, units: &str) -> Result<ScopeImport, ImportError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        ImportError::at(file, format!("line {line}"), "not UTF-8 text")
    })?;
    let mut header: Option<(String, String)> = None;
    let mut rows: Vec<(usize, f64, f64)> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let number = i + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 2 {
            return Err(ImportError::at(
                file,
                format!("line {number}"),
                format!("{} columns; expected two (time in s, value)", fields.len()),
            ));
        }
        let time = fields[0].parse::<f64>();
        let value = fields[1].parse::<f64>();
        if rows.is_empty() && header.is_none() && time.is_err() && value.is_err() {
            header = Some((fields[0].to_string(), fields[1].to_string()));
            continue;
        }
        let field =
            |column: usize, name: &str, parsed: Result<f64, _>| -> Result<f64, ImportError> {
                match parsed {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(ImportError::at(
                        file,
                        format!("line {number}, field {column} ({name})"),
                        format!("{:?} is not a finite number", fields[column - 1]),
                    )),
                }
            };
        let t = field(1, "time", time)?;
        let v = field(2, "value", value)?;
        if v.abs() > f64::from(f32::MAX) {
            return Err(ImportError::at(
                file,
                format!("line {number}, field 2 (value)"),
                format!("{v} is beyond float32"),
            ));
        }
        if let Some(&(previous_line, previous, _)) = rows.last()
            && t <= previous
        {
            return Err(ImportError::at(
                file,
                format!("line {number}, field 1 (time)"),
                format!("{t} s does not come after {previous} s on line {previous_line}"),
            ));
        }
        rows.push((number, t, v));
    }
    if rows.len() < 2 {
        return Err(ImportError::at(
            file,
            "rows",
            format!(
                "{} samples; at least two are needed for a time step",
                rows.len()
            ),
        ));
    }
    let (t0, t_last) = (rows[0].1, rows[rows.len() - 1].1);
    let dt = (t_last - t0) / (rows.len() - 1) as f64;
    for (i, &(number, t, _)) in rows.iter().enumerate() {
        let off = (t - (t0 + i as f64 * dt)).abs();
        if off > SPACING_TOLERANCE * dt {
            return Err(ImportError::at(
                file,
                format!("line {number}, field 1 (time)"),
                format!(
                    "{t} s is {:.3} steps off the even grid of {dt:e} s (tolerance {SPACING_TOLERANCE})",
                    off / dt
                ),
            ));
        }
    }
    let (time_name, value_name) = header.unwrap_or(("t_s".to_string(), "value".to_string()));
    let channel = ImportedChannel {
        name: value_name.clone(),
        t0_s: t0,
        dt_s: dt,
        values: rows.iter().map(|r| r.2 as f32).collect(),
        units: units.to_string(),
        description: format!("{time_name},{value_name}"),
    };
    check_channel(file, "column 2", &channel)?;
    Ok(ScopeImport {
        importer: IMPORTER,
        instrument: unknown_instrument(),
        channels: vec![channel],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_header_is_optional_and_times_must_climb_evenly() {
        let path = Path::new("p.csv");
        let a = parse(b"time_s,volts\n0,1\n1e-9,2\n2e-9,3\n", path, "V").unwrap();
        let b = parse(b"0,1\n1e-9,2\n2e-9,3\n", path, "V").unwrap();
        assert_eq!(a.channels[0].values, b.channels[0].values);
        assert_eq!(a.channels[0].name, "volts");
        let err = parse(b"0,1\n2e-9,2\n1e-9,3\n", path, "V")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("line 3, field 1 (time)") && err.contains("does not come after"),
            "{err}"
        );
        let err = parse(b"0,1\n1e-9,2\n3e-9,3\n4e-9,3\n", path, "V")
            .unwrap_err()
            .to_string();
        assert!(err.contains("off the even grid"), "{err}");
        let err = parse(b"0,1\n1e-9,NaN\n", path, "V")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2, field 2 (value)"), "{err}");
        let err = parse(b"t,v\n", path, "V").unwrap_err().to_string();
        assert!(err.contains("0 samples"), "{err}");
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = parse(&bytes, Path::new("p.csv"), "V");
        }

        #[test]
        fn csv_like_text_never_panics(text in "([-0-9.eE,a-z]{0,16}\n){0,10}") {
            let _ = parse(text.as_bytes(), Path::new("p.csv"), "V");
        }
    }
}
