//! The convergence table: one row per render of a method at one effort, written as CSV.

use super::{ErrorFigures, REPORTED_BOUNCES};

/// One render in a convergence study.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceRow {
    pub method: String,
    /// Samples per pixel for `path`, cell size in metres for `cells`.
    pub effort: f64,
    pub effort_unit: String,
    /// Wall-clock seconds of the render call alone.
    pub wall_s: f64,
    pub errors: ErrorFigures,
}

/// `method,effort,effort_unit,wall_s,rel_l1,rel_l2,rel_l1_bounce_1,...,rel_l1_bounce_4`.
pub fn convergence_header() -> String {
    let mut header = "method,effort,effort_unit,wall_s,rel_l1,rel_l2".to_string();
    for k in 1..=REPORTED_BOUNCES {
        header.push_str(&format!(",rel_l1_bounce_{k}"));
    }
    header
}

/// The whole table as CSV text; a bounce error the reference cannot give is an empty field.
pub fn convergence_csv(rows: &[ConvergenceRow]) -> String {
    let mut text = convergence_header();
    text.push('\n');
    for row in rows {
        text.push_str(&convergence_csv_row(row));
    }
    text
}

/// One row of the table, with its newline, so a long study can write each row as it finishes.
pub fn convergence_csv_row(row: &ConvergenceRow) -> String {
    let mut text = format!(
        "{},{},{},{:.6},{:.6e},{:.6e}",
        row.method, row.effort, row.effort_unit, row.wall_s, row.errors.rel_l1, row.errors.rel_l2
    );
    for e in row.errors.bounce_rel_l1 {
        text.push(',');
        if let Some(e) = e {
            text.push_str(&format!("{e:.6e}"));
        }
    }
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_have_as_many_fields_as_the_header() {
        let row = ConvergenceRow {
            method: "path".into(),
            effort: 1024.0,
            effort_unit: "samples_per_pixel".into(),
            wall_s: 0.5,
            errors: ErrorFigures {
                rel_l1: 0.1,
                rel_l2: 0.2,
                bounce_rel_l1: [Some(0.1), None, None, None],
            },
        };
        let text = convergence_csv(&[row]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0].split(',').count(), lines[1].split(',').count());
        assert!(lines[1].starts_with("path,1024,samples_per_pixel,0.500000,1.000000e-1,"));
    }
}
