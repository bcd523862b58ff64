//! Numbers that are checked while the scene file is parsed, so an error points at the exact value.
//!
//! Each type validates in `TryFrom`, which serde calls through `#[serde(try_from)]`; the parser
//! then reports the message with the line, column and JSON path of the offending number.
//! (JSON itself cannot hold NaN or infinity; a literal too large for f64 is rejected by the parser.)

use serde::Deserialize;

/// A fraction in [0, 1]: albedo, reflectance.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct UnitInterval(pub f64);

impl TryFrom<f64> for UnitInterval {
    type Error = String;
    fn try_from(x: f64) -> Result<Self, String> {
        if (0.0..=1.0).contains(&x) {
            Ok(UnitInterval(x))
        } else {
            Err(format!(
                "expected a fraction in [0, 1] (albedo or reflectance), got {x}"
            ))
        }
    }
}

/// A strictly positive, finite number: widths, radii, energies.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct Positive(pub f64);

impl TryFrom<f64> for Positive {
    type Error = String;
    fn try_from(x: f64) -> Result<Self, String> {
        if x > 0.0 && x.is_finite() {
            Ok(Positive(x))
        } else {
            Err(format!("expected a positive number, got {x}"))
        }
    }
}

/// A count of at least one: bins, pixels, zones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(try_from = "u64")]
pub struct Count(pub usize);

impl TryFrom<u64> for Count {
    type Error = String;
    fn try_from(n: u64) -> Result<Self, String> {
        if n == 0 {
            return Err("expected a count of at least 1, got 0".to_string());
        }
        usize::try_from(n)
            .map(Count)
            .map_err(|_| format!("count {n} does not fit this machine's address space"))
    }
}

/// An angle in degrees strictly between 0 and 180: a full field of view or a cone half-angle.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct OpenAngleDeg(pub f64);

impl TryFrom<f64> for OpenAngleDeg {
    type Error = String;
    fn try_from(x: f64) -> Result<Self, String> {
        if x > 0.0 && x < 180.0 {
            Ok(OpenAngleDeg(x))
        } else {
            Err(format!(
                "expected an angle in degrees strictly between 0 and 180, got {x}"
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_outside_their_range_are_refused() {
        assert!(UnitInterval::try_from(1.5).is_err());
        assert!(UnitInterval::try_from(-0.0).is_ok());
        assert!(Positive::try_from(0.0).is_err());
        assert!(Positive::try_from(f64::INFINITY).is_err());
        assert!(Count::try_from(0).is_err());
        assert!(OpenAngleDeg::try_from(180.0).is_err());
        assert!(OpenAngleDeg::try_from(179.9).is_ok());
    }
}
