//! An entry of an instrument's error queue (`:SYSTem:ERRor?`, `code,"text"`), its SCPI class,
//! and whether it makes a capture's record untrustworthy.
//!
//! SCPI-99 (volume 2, chapter 21) numbers the standard errors by class: -100 to -199 command
//! errors (the instrument could not parse a command), -200 to -299 execution errors (it parsed
//! one but could not carry it out, -222 "Data out of range" among them), -300 to -399
//! device-specific errors, -400 to -499 query errors; positive codes are the instrument's own,
//! and 0 is "No error", which ends the queue.

use serde::{Deserialize, Serialize};

/// One error queue entry as the instrument sent it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InstrumentError {
    pub code: i32,
    /// The reply exactly as sent (`-222,"Data out of range"`), trimmed.
    pub message: String,
}

/// SCPI's classes of errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorClass {
    Command,
    Execution,
    DeviceSpecific,
    Query,
    /// A positive code: the instrument's own meaning.
    InstrumentDefined,
}

impl InstrumentError {
    /// Parse a reply to `:SYSTem:ERRor?`: `Ok(None)` for "No error" (code 0), `Err` with the
    /// reply for anything that does not start with an integer code. A header some dialects
    /// put first (`:SYST:ERR -222,...`) is skipped.
    pub fn parse(reply: &str) -> Result<Option<InstrumentError>, String> {
        let text = reply.trim();
        let body = match text.split_once(' ') {
            Some((head, rest)) if head.starts_with(':') || head.ends_with("ERR") => rest.trim(),
            _ => text,
        };
        let code_text = body.split(',').next().unwrap_or("").trim();
        let code: i32 = code_text
            .parse()
            .map_err(|_| format!("{text:?} does not start with an error code"))?;
        if code == 0 {
            return Ok(None);
        }
        Ok(Some(InstrumentError {
            code,
            message: body.to_string(),
        }))
    }

    pub fn class(&self) -> ErrorClass {
        match self.code {
            -199..=-100 => ErrorClass::Command,
            -299..=-200 => ErrorClass::Execution,
            -399..=-300 => ErrorClass::DeviceSpecific,
            -499..=-400 => ErrorClass::Query,
            _ => ErrorClass::InstrumentDefined,
        }
    }

    /// Whether a capture must stop: a command the instrument did not understand or could not
    /// carry out means a setting or a readout was not what the driver asked for, so the record
    /// is not the one the capture says it is. Device-specific, query and instrument-defined
    /// errors are recorded and the capture goes on (a query error is caught by the reply
    /// checks already; the others say nothing the record's own checks do not).
    pub fn refuses_capture(&self) -> bool {
        matches!(self.class(), ErrorClass::Command | ErrorClass::Execution)
    }
}

impl std::fmt::Display for InstrumentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replies_parse_into_codes_and_classes() {
        assert_eq!(InstrumentError::parse("0,\"No error\"\n").unwrap(), None);
        assert_eq!(InstrumentError::parse("+0,\"No error\"").unwrap(), None);
        let e = InstrumentError::parse("-222,\"Data out of range\"")
            .unwrap()
            .unwrap();
        assert_eq!(e.code, -222);
        assert_eq!(e.class(), ErrorClass::Execution);
        assert!(e.refuses_capture());
        let e = InstrumentError::parse(":SYST:ERR -310,\"System error\"")
            .unwrap()
            .unwrap();
        assert_eq!((e.code, e.class()), (-310, ErrorClass::DeviceSpecific));
        assert!(!e.refuses_capture());
        assert_eq!(e.message, "-310,\"System error\"");
        assert!(
            !InstrumentError::parse("+12,\"Overload\"")
                .unwrap()
                .unwrap()
                .refuses_capture()
        );
        assert!(InstrumentError::parse("1.000000e-03").is_err());
        assert!(InstrumentError::parse("").is_err());
    }
}
