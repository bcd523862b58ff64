//! `tprf import sigrok-csv`: sigrok-cli's CSV output (`-O csv`) of analog channels into a scope
//! capture, one shot per channel and frame. What the output module writes (libsigrok's
//! `output/csv.c`, default options): comment lines starting with `;` (`; Channels (2/4): CH1,
//! CH2`, `; Samplerate: 1 GHz`), one label line (each channel's unit, or its name with
//! `label=channel`), then one row of `%g` values per sample, and a blank line between frames.
//! With `time=true` the first column is the sample's time as a whole number of the unit its
//! label names (`nanoseconds`, ...: the smallest power of 1000 of a second at or above the rate),
//! rounded down; with `trigger=true` a last `Trigger` column, which is dropped.
//!
//! Debian's sigrok-cli 0.5.2 also writes, before the label line, each analog sample once more as
//! a line `NAME: VALUE UNIT` (`A1: 3.0902 V DC`), channel after channel; those lines repeat the
//! columns at fewer digits and are skipped (checked against its own output in
//! `tests/sigrok_export.rs`).

use super::ImportError;
use super::scope_import::{ImportedChannel, ScopeImport, check_channel, unknown_instrument};
use super::sigrok_sr::parse_rate;
use std::path::Path;

pub const IMPORTER: &str = "sigrok-csv";

/// The time column's labels (units of `label=units`, then of `label=channel`), with seconds per
/// unit where the label says it.
const TIME_LABELS: [(&str, Option<f64>); 7] = [
    ("samples", None),
    ("milliseconds", Some(1e-3)),
    ("microseconds", Some(1e-6)),
    ("nanoseconds", Some(1e-9)),
    ("picoseconds", Some(1e-12)),
    ("femtoseconds", Some(1e-15)),
    ("attoseconds", Some(1e-18)),
];

/// Seconds per unit of sigrok's time column at `rate`: it counts in the smallest power of 1000
/// per second that is at least the rate.
fn time_unit_s(rate: f64) -> f64 {
    let mut scale = 1.0;
    while scale < rate {
        scale *= 1000.0;
    }
    1.0 / scale
}

/// Whether `line` is sigrok-cli's `NAME: VALUE UNIT` line of one analog sample: a channel the
/// comments name (any name without a comma when they name none), a colon, a number.
fn is_analog_echo(line: &str, channels: Option<&[String]>) -> bool {
    let Some((name, rest)) = line.split_once(": ") else {
        return false;
    };
    let named = match channels {
        Some(list) => list.iter().any(|c| c == name.trim()),
        None => !name.trim().is_empty() && !name.contains(','),
    };
    named
        && rest
            .split_whitespace()
            .next()
            .is_some_and(|v| v.parse::<f64>().is_ok())
}

/// Parse sigrok-cli CSV (`file` names it in errors); `units` for channels whose label is a name.
pub fn parse(bytes: &[u8], file: &Path, units: &str) -> Result<ScopeImport, ImportError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        ImportError::at(file, format!("line {line}"), "not UTF-8 text")
    })?;
    let mut rate: Option<f64> = None;
    let mut channel_names: Option<Vec<String>> = None;
    let mut comments = String::new();
    let mut labels: Option<Vec<String>> = None;
    // Frames of rows of (line, fields).
    let mut frames: Vec<Vec<(usize, Vec<f64>)>> = vec![Vec::new()];
    let mut columns: Option<usize> = None;
    for (i, line) in text.lines().enumerate() {
        let number = i + 1;
        let line = line.trim_end_matches('\r');
        if let Some(comment) = line.strip_prefix(';') {
            comments.push_str(line);
            comments.push('\n');
            let comment = comment.trim();
            if let Some(r) = comment.strip_prefix("Samplerate:") {
                rate = Some(parse_rate(r).ok_or_else(|| {
                    ImportError::at(
                        file,
                        format!("line {number}"),
                        format!("sample rate {:?} is not a rate", r.trim()),
                    )
                })?);
            } else if let Some(rest) = comment.strip_prefix("Channels")
                && let Some((_, list)) = rest.split_once(':')
            {
                channel_names = Some(list.split(',').map(|n| n.trim().to_string()).collect());
            }
            continue;
        }
        if line.trim().is_empty() {
            if frames.last().is_some_and(|f| !f.is_empty()) {
                frames.push(Vec::new());
            }
            continue;
        }
        if labels.is_none() && is_analog_echo(line, channel_names.as_deref()) {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if labels.is_none() && columns.is_none() && fields[0].parse::<f64>().is_err() {
            labels = Some(fields.iter().map(|f| f.to_string()).collect());
            columns = Some(fields.len());
            continue;
        }
        let expected = *columns.get_or_insert(fields.len());
        if fields.len() != expected {
            return Err(ImportError::at(
                file,
                format!("line {number}"),
                format!("{} columns, the first row has {expected}", fields.len()),
            ));
        }
        let mut row = Vec::with_capacity(fields.len());
        for (c, f) in fields.iter().enumerate() {
            let v: f64 = f
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    let column = labels
                        .as_ref()
                        .and_then(|l| l.get(c))
                        .map(|l| format!(" ({l})"))
                        .unwrap_or_default();
                    ImportError::at(
                        file,
                        format!("line {number}, field {}{column}", c + 1),
                        format!("{f:?} is not a finite number"),
                    )
                })?;
            row.push(v);
        }
        frames
            .last_mut()
            .expect("one frame at least")
            .push((number, row));
    }
    if frames.last().is_some_and(Vec::is_empty) {
        frames.pop();
    }
    let columns = columns.unwrap_or(0);
    if frames.is_empty() {
        return Err(ImportError::at(file, "rows", "no samples"));
    }
    // Which columns are time, trigger and channels.
    let label = |c: usize| labels.as_ref().map(|l| l[c].as_str());
    let time_column = label(0).and_then(|l| {
        if l.starts_with("Time") {
            Some(None)
        } else {
            TIME_LABELS
                .iter()
                .find(|(name, _)| *name == l)
                .map(|(_, s)| *s)
        }
    });
    let has_trigger = columns > 0 && label(columns - 1) == Some("Trigger");
    let first = usize::from(time_column.is_some());
    let last = columns - usize::from(has_trigger);
    if first >= last {
        return Err(ImportError::at(file, "labels", "no channel columns"));
    }
    let count = last - first;
    let dt = match (rate, time_column) {
        (Some(r), _) => 1.0 / r,
        (None, Some(Some(unit))) => {
            let rows = &frames[0];
            if rows.len() < 2 {
                return Err(ImportError::at(
                    file,
                    "rows",
                    "no sample rate and one row: no time step",
                ));
            }
            (rows[rows.len() - 1].1[0] - rows[0].1[0]) * unit / (rows.len() - 1) as f64
        }
        _ => {
            return Err(ImportError::at(
                file,
                "header",
                "no sample rate: neither a `; Samplerate:` comment nor a time column in seconds",
            ));
        }
    };
    if !(dt.is_finite() && dt > 0.0) {
        return Err(ImportError::at(
            file,
            "time column",
            format!("time step {dt} s"),
        ));
    }
    let unit_s = match time_column {
        Some(Some(unit)) => Some(unit),
        Some(None) => rate.map(time_unit_s),
        None => None,
    };
    // sigrok counts samples across frames; its time column is that count in its unit, rounded
    // down, so each value must be within one unit of the count's time.
    let mut sample = 0usize;
    let mut channels = Vec::new();
    for (f, rows) in frames.iter().enumerate() {
        if let Some(unit) = unit_s {
            for (k, (number, row)) in rows.iter().enumerate() {
                let expected = (sample + k) as f64 * dt / unit;
                if !(row[0] >= expected.floor() - 1.0 && row[0] <= expected + 1.0) {
                    return Err(ImportError::at(
                        file,
                        format!("line {number}, field 1 (time)"),
                        format!(
                            "{} is not sample {}'s time, {expected} units of {unit:e} s",
                            row[0],
                            sample + k
                        ),
                    ));
                }
            }
        }
        for c in first..last {
            let name = match (&channel_names, label(c)) {
                (Some(names), _) if names.len() == count => names[c - first].clone(),
                (_, Some(l)) => l.to_string(),
                _ => format!("column {}", c + 1),
            };
            // With `label=units`, the label is the unit; with `label=channel`, the name.
            let channel_units = match label(c) {
                Some(l) if l != name => l.to_string(),
                _ => units.to_string(),
            };
            let channel = ImportedChannel {
                name: name.clone(),
                t0_s: sample as f64 * dt,
                dt_s: dt,
                values: rows.iter().map(|(_, row)| row[c] as f32).collect(),
                units: channel_units,
                description: comments.clone(),
            };
            check_channel(file, &format!("frame {}, channel {name}", f + 1), &channel)?;
            channels.push(channel);
        }
        sample += rows.len();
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

    const TWO_CHANNELS: &str = "; CSV generated by libsigrok 0.6.0\n; from Rigol DS on Sat Dec 19 00:00:00 2026\n\
        ; Channels (2/4): CH1, CH2\n; Samplerate: 1 GHz\nnanoseconds,V,V\n0,0.5,-1\n1,0.25,-2\n2,0.125,-3\n";

    #[test]
    fn channels_rate_units_and_time_are_read() {
        let import = parse(TWO_CHANNELS.as_bytes(), Path::new("s.csv"), "V").unwrap();
        assert_eq!(import.channels.len(), 2);
        let ch2 = &import.channels[1];
        assert_eq!((ch2.name.as_str(), ch2.units.as_str()), ("CH2", "V"));
        assert_eq!(ch2.values, vec![-1.0, -2.0, -3.0]);
        assert_eq!(ch2.dt_s, 1e-9);
        let skewed = TWO_CHANNELS.replace("\n2,0.125", "\n5,0.125");
        let err = parse(skewed.as_bytes(), Path::new("s.csv"), "V")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 8, field 1 (time)"), "{err}");
        let no_rate = TWO_CHANNELS
            .replace("; Samplerate: 1 GHz\n", "")
            .replace("nanoseconds,", "")
            .replace("\n0,", "\n")
            .replace("\n1,", "\n")
            .replace("\n2,", "\n");
        let err = parse(no_rate.as_bytes(), Path::new("s.csv"), "V")
            .unwrap_err()
            .to_string();
        assert!(err.contains("no sample rate"), "{err}");
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = parse(&bytes, Path::new("s.csv"), "V");
        }

        #[test]
        fn csv_like_text_never_panics(text in "(;[ a-zA-Z:0-9,]{0,20}\n){0,3}([-0-9.e,a-zA-Z ]{0,16}\n){0,10}") {
            let _ = parse(text.as_bytes(), Path::new("s.csv"), "V");
        }
    }
}
