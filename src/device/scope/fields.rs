//! Reading numbers out of preamble text, with errors that name the field and show the text.

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PreambleError {
    #[error("field {field} is missing (got {count} fields: {text:?})")]
    Missing {
        field: &'static str,
        count: usize,
        text: String,
    },
    #[error("field {field} is {value:?}, not a number")]
    NotANumber { field: &'static str, value: String },
    #[error("field {field} is {value}, {problem}")]
    OutOfRange {
        field: &'static str,
        value: String,
        problem: &'static str,
    },
    #[error("field {field} is {value:?}, which this driver does not read ({hint})")]
    Unsupported {
        field: &'static str,
        value: String,
        hint: &'static str,
    },
}

/// A finite number from `text`, named `field` in errors; accepts an SCPI unit suffix such as `V`.
pub(crate) fn number(field: &'static str, text: &str) -> Result<f64, PreambleError> {
    let trimmed = text.trim();
    let numeric = trimmed.trim_end_matches(|c: char| c.is_ascii_alphabetic() || c == '/');
    match numeric.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(PreambleError::NotANumber {
            field,
            value: trimmed.chars().take(40).collect(),
        }),
    }
}

/// A number that must be finite and strictly positive (a scale or an interval).
pub(crate) fn positive(field: &'static str, text: &str) -> Result<f64, PreambleError> {
    let v = number(field, text)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(PreambleError::OutOfRange {
            field,
            value: v.to_string(),
            problem: "must be positive",
        })
    }
}

/// A point count: a whole number from 1 to [`super::MAX_POINTS`].
pub(crate) fn points(field: &'static str, text: &str) -> Result<usize, PreambleError> {
    let v = number(field, text)?;
    if v.fract() != 0.0 || v < 1.0 || v > super::MAX_POINTS as f64 {
        return Err(PreambleError::OutOfRange {
            field,
            value: v.to_string(),
            problem: "must be a whole number of points from 1 to 200 000 000",
        });
    }
    Ok(v as usize)
}

/// Field `index` of a split preamble.
pub(crate) fn nth<'a>(
    fields: &[&'a str],
    index: usize,
    name: &'static str,
    text: &str,
) -> Result<&'a str, PreambleError> {
    fields
        .get(index)
        .copied()
        .ok_or_else(|| PreambleError::Missing {
            field: name,
            count: fields.len(),
            text: text.chars().take(200).collect(),
        })
}
