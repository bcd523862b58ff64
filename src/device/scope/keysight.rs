//! Keysight InfiniiVision: commands, the `:WAVeform:PREamble?` parser, and the driver.
//!
//! The preamble has the same ten fields as Rigol's (format, type, points, count, xincrement,
//! xorigin, xreference, yincrement, yorigin, yreference) but a different formula:
//! volts = (code - yreference) * yincrement + yorigin. InfiniiVision has no start/stop window
//! for `:WAVeform:DATA?`: the whole record (at most `:WAVeform:POINts`) comes in one block.

use super::fields::{PreambleError, nth, number, points, positive};
use super::poll::{Status, poll_until_done};
use super::scpi_scope::{ReadbackQueries, ScpiDialect, ScpiScope};
use super::{
    ChannelSetup, Dialect, Preamble, SampleEncoding, ScopeError, Slope, Timebase, Trigger,
    VoltsFormula, nr3, preamble_error, read_chunks,
};
use crate::device::scpi::ScpiPort;
use crate::device::transport::Transport;
use std::time::Duration;

/// Bit 3 of the Operation Status Condition register: set while an acquisition runs.
const RUN_BIT: u32 = 1 << 3;

pub fn readout_commands(channel: u8) -> Vec<String> {
    vec![
        format!(":WAVeform:SOURce CHANnel{channel}"),
        ":WAVeform:FORMat BYTE".to_string(),
        ":WAVeform:UNSigned 1".to_string(),
        ":WAVeform:POINts:MODE RAW".to_string(),
        ":WAVeform:POINts MAX".to_string(),
    ]
}

/// Parse `:WAVeform:PREamble?`. Only BYTE (format 0) is read: it is what the driver asks for.
pub fn parse_preamble(text: &str) -> Result<Preamble, PreambleError> {
    let fields: Vec<&str> = text.trim().split(',').collect();
    let format = number("format", nth(&fields, 0, "format", text)?)?;
    if format != 0.0 {
        return Err(PreambleError::Unsupported {
            field: "format",
            value: fields[0].trim().to_string(),
            hint: "the driver reads :WAVeform:FORMat BYTE (0)",
        });
    }
    let points = points("points", nth(&fields, 2, "points", text)?)?;
    let x_increment = positive("xincrement", nth(&fields, 4, "xincrement", text)?)?;
    let x_origin = number("xorigin", nth(&fields, 5, "xorigin", text)?)?;
    let x_reference = number("xreference", nth(&fields, 6, "xreference", text)?)?;
    let y_increment = positive("yincrement", nth(&fields, 7, "yincrement", text)?)?;
    let y_origin = number("yorigin", nth(&fields, 8, "yorigin", text)?)?;
    let y_reference = number("yreference", nth(&fields, 9, "yreference", text)?)?;
    if fields.len() > 10 {
        return Err(PreambleError::OutOfRange {
            field: "preamble",
            value: fields.len().to_string(),
            problem: "fields; an InfiniiVision preamble has 10",
        });
    }
    Ok(Preamble {
        points,
        encoding: SampleEncoding::U8,
        // time = (i - xreference) * xincrement + xorigin
        t0_s: x_origin - x_reference * x_increment,
        dt_s: x_increment,
        formula: VoltsFormula::Keysight {
            y_increment,
            y_origin,
            y_reference,
        },
        units: "V".to_string(),
        text: text.trim().to_string(),
    })
}

/// Whether an `:OPERegister:CONDition?` reply says the acquisition is over.
pub(crate) fn acquisition_status(reply: &str) -> Status {
    match reply.trim().trim_start_matches('+').parse::<u32>() {
        Ok(bits) if bits & RUN_BIT == 0 => Status::Done,
        Ok(_) => Status::Waiting,
        Err(_) => Status::Failed,
    }
}

/// The InfiniiVision dialect: its commands, and how it waits and reads.
#[derive(Debug, Default)]
pub struct Commands;

/// An InfiniiVision scope behind any transport.
pub type Keysight<T> = ScpiScope<Commands, T>;

impl ScpiDialect for Commands {
    const DIALECT: Dialect = Dialect::Keysight;

    fn channel_commands(channel: u8, setup: &ChannelSetup) -> Vec<String> {
        vec![
            format!(":CHANnel{channel}:DISPlay 1"),
            format!(":CHANnel{channel}:SCALe {}", nr3(setup.volts_per_div)),
            format!(":CHANnel{channel}:OFFSet {}", nr3(setup.offset_v)),
        ]
    }

    fn timebase_commands(timebase: &Timebase) -> Vec<String> {
        vec![
            format!(":TIMebase:SCALe {}", nr3(timebase.seconds_per_div)),
            format!(":TIMebase:POSition {}", nr3(timebase.delay_s)),
        ]
    }

    fn trigger_commands(trigger: &Trigger) -> Vec<String> {
        let slope = match trigger.slope {
            Slope::Rising => "POSitive",
            Slope::Falling => "NEGative",
        };
        vec![
            ":TRIGger:MODE EDGE".to_string(),
            format!(":TRIGger:EDGE:SOURce CHANnel{}", trigger.channel),
            format!(":TRIGger:EDGE:SLOPe {slope}"),
            format!(":TRIGger:EDGE:LEVel {}", nr3(trigger.level_v)),
        ]
    }

    fn averaging_commands(count: u32) -> Vec<String> {
        if count <= 1 {
            vec![":ACQuire:TYPE NORMal".to_string()]
        } else {
            vec![
                ":ACQuire:TYPE AVERage".to_string(),
                format!(":ACQuire:COUNt {}", count.min(65536)),
            ]
        }
    }

    fn single_commands() -> Vec<String> {
        vec![":SINGle".to_string()]
    }

    fn scale_query(channel: u8) -> String {
        format!(":CHANnel{channel}:SCALe?")
    }

    fn readback_queries(channel: u8, _trigger_channel: u8) -> ReadbackQueries {
        ReadbackQueries {
            volts_per_div: format!(":CHANnel{channel}:SCALe?"),
            offset_v: format!(":CHANnel{channel}:OFFSet?"),
            seconds_per_div: ":TIMebase:SCALe?".to_string(),
            delay_s: ":TIMebase:POSition?".to_string(),
            trigger_level_v: ":TRIGger:EDGE:LEVel?".to_string(),
            averages: ":ACQuire:COUNt?".to_string(),
        }
    }

    fn wait_for_trigger<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        timeout: Duration,
    ) -> Result<(), ScopeError> {
        poll_until_done(port, ":OPERegister:CONDition?", timeout, acquisition_status)
    }

    fn read_preamble<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        channel: u8,
    ) -> Result<Preamble, ScopeError> {
        let text = port.query_after(&readout_commands(channel), ":WAVeform:PREamble?")?;
        parse_preamble(&text).map_err(|source| preamble_error(port, Self::DIALECT, source))
    }

    fn read_data<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        _channel: u8,
        preamble: &Preamble,
    ) -> Result<Vec<u8>, ScopeError> {
        // One block for the whole record; its cap is the record the preamble announced.
        read_chunks(port, preamble, preamble.points, false, |port, _, _| {
            Ok(port.send(":WAVeform:DATA?")?)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_preamble_with_keysight_formula() {
        let p = parse_preamble("+0,+0,+62500,+1,+8.00000000E-10,-2.50000000E-05,+0,+7.81250000E-03,-1.00000000E-01,+128").unwrap();
        assert_eq!(p.points, 62_500);
        assert_eq!(p.t0_s, -2.5e-5);
        assert!((p.formula.volts(138.0) - (10.0 * 7.8125e-3 - 0.1)).abs() < 1e-12);
    }

    #[test]
    fn refuses_malformed_preambles_naming_the_field() {
        for (text, field) in [
            ("4,0,100,1,1e-9,0,0,1e-3,0,128", "format"),
            ("0,0,0,1,1e-9,0,0,1e-3,0,128", "points"),
            ("0,0,100,1,1e-9,0,0,-1e-3,0,128", "yincrement"),
            ("0,0,100,1,1e-9,0,0,1e-3,0", "yreference"),
            ("0,0,100,1,inf,0,0,1e-3,0,128", "xincrement"),
        ] {
            let err = parse_preamble(text).unwrap_err();
            assert!(err.to_string().contains(field), "{text:?}: {err}");
        }
    }

    #[test]
    fn the_run_bit_decides_when_the_acquisition_is_over() {
        assert!(matches!(acquisition_status("+8"), Status::Waiting));
        assert!(matches!(acquisition_status("+0"), Status::Done));
        assert!(matches!(acquisition_status("+4128"), Status::Done));
        assert!(matches!(acquisition_status("x"), Status::Failed));
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,120}") {
            let _ = parse_preamble(&text);
        }
    }
}
