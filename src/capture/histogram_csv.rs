//! A histogram frame's counts on disk: `histogram-NNNN.csv`, one row per bin, columns
//! `bin,reference,zone_1,..,zone_N` (no `reference` column when the sensor has none), counts in
//! Rust's shortest round-trip form so a reader gets back exactly the numbers written.

use super::CaptureError;
use std::fmt::Write as _;
use std::path::Path;

/// The header row for `zones` zones, with or without the reference column.
fn header(zones: usize, reference: bool) -> String {
    let mut h = String::from("bin");
    if reference {
        h.push_str(",reference");
    }
    for z in 1..=zones {
        let _ = write!(h, ",zone_{z}");
    }
    h
}

/// The CSV of one frame; every zone (and the reference) must have `bins` counts.
pub(crate) fn frame_csv(zones: &[Vec<f64>], reference: Option<&[f64]>, bins: usize) -> String {
    let mut csv = header(zones.len(), reference.is_some());
    csv.push('\n');
    for bin in 0..bins {
        let _ = write!(csv, "{bin}");
        if let Some(r) = reference {
            let _ = write!(csv, ",{}", r[bin]);
        }
        for zone in zones {
            let _ = write!(csv, ",{}", zone[bin]);
        }
        csv.push('\n');
    }
    csv
}

/// Parse a frame's CSV: `(zones[zone][bin], reference)`. Errors name the line and column.
pub fn parse_frame_csv(
    bytes: &[u8],
    path: &Path,
    zones: usize,
    reference: bool,
    bins: usize,
) -> Result<(Vec<Vec<f64>>, Option<Vec<f64>>), CaptureError> {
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
    let expected = header(zones, reference);
    let mut lines = text.lines();
    let first = lines.next().unwrap_or("");
    if first != expected {
        return Err(corrupt(
            1,
            format!("header {first:?}, expected {expected:?}"),
        ));
    }
    let columns = zones + usize::from(reference);
    let mut counts = vec![Vec::with_capacity(bins); columns];
    let mut rows = 0;
    for (i, line) in lines.enumerate() {
        let number = i + 2;
        if rows == bins {
            return Err(corrupt(number, format!("more than {bins} bins")));
        }
        let mut fields = line.split(',');
        let bin = fields.next().unwrap_or("");
        if bin.parse::<usize>().ok() != Some(rows) {
            return Err(corrupt(number, format!("bin {bin:?}, expected {rows}")));
        }
        for (c, column) in counts.iter_mut().enumerate() {
            let name = if reference && c == 0 {
                "reference".to_string()
            } else {
                format!("zone_{}", c + 1 - usize::from(reference))
            };
            let field = fields
                .next()
                .ok_or_else(|| corrupt(number, format!("no {name} column")))?;
            let value: f64 = field
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    corrupt(number, format!("{name} {field:?} is not a finite number"))
                })?;
            column.push(value);
        }
        if fields.next().is_some() {
            return Err(corrupt(
                number,
                format!("more than {} columns", columns + 1),
            ));
        }
        rows += 1;
    }
    if rows != bins {
        return Err(corrupt(
            rows + 2,
            format!("{rows} bins, capture.json records {bins}"),
        ));
    }
    let reference = reference.then(|| counts.remove(0));
    Ok((counts, reference))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn counts_come_back_exactly_and_errors_name_line_and_column() {
        let zones = vec![vec![0.0, 1.0, 16_777_215.0], vec![0.1, 2.5e-7, 3.0]];
        let reference = vec![9.0, 8.0, 7.0];
        let csv = frame_csv(&zones, Some(&reference), 3);
        assert!(csv.starts_with("bin,reference,zone_1,zone_2\n0,9,0,0.1\n"));
        let path = Path::new("h.csv");
        let (z, r) = parse_frame_csv(csv.as_bytes(), path, 2, true, 3).unwrap();
        assert_eq!((z, r), (zones, Some(reference)));
        let bad = csv.replace("1,8,1,", "1,8,x,");
        let err = parse_frame_csv(bad.as_bytes(), path, 2, true, 3).unwrap_err();
        assert!(err.to_string().contains("line 3: zone_1 \"x\""), "{err}");
        let err = parse_frame_csv(csv.as_bytes(), path, 2, true, 4).unwrap_err();
        assert!(
            err.to_string().contains("3 bins, capture.json records 4"),
            "{err}"
        );
        let err = parse_frame_csv(csv.as_bytes(), path, 2, false, 3).unwrap_err();
        assert!(err.to_string().contains("line 1: header"), "{err}");
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = parse_frame_csv(&bytes, Path::new("h.csv"), 2, true, 3);
        }
    }
}
