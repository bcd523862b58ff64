//! Rigol DS1000Z: commands, the `:WAV:PRE?` parser, and the driver.
//!
//! Raw-memory readout (docs/instruments.md): `:STOP`, `:WAV:SOUR CHANn`, `:WAV:MODE RAW`,
//! `:WAV:FORM BYTE`, then `:WAV:STAR`/`:WAV:STOP`/`:WAV:DATA?` per chunk of at most 250 000
//! points. The preamble is ten comma-separated numbers: format, type, points, count, xincrement,
//! xorigin, xreference, yincrement, yorigin, yreference.

use super::fields::{PreambleError, nth, number, points, positive};
use super::poll::{Status, poll_until_done};
use super::scpi_scope::{ReadbackQueries, ScpiDialect, ScpiScope};
use super::{
    ChannelSetup, Dialect, Preamble, SampleEncoding, ScopeError, Slope, Timebase, Trigger,
    VoltsFormula, nr3, preamble_error, read_chunks, send_all,
};
use crate::device::scpi::ScpiPort;
use crate::device::transport::Transport;
use std::time::Duration;

/// Most points one `:WAV:DATA?` may return in BYTE format (250 000; 125 000 in WORD).
pub const BYTE_CHUNK_POINTS: usize = 250_000;

pub fn readout_commands(channel: u8) -> Vec<String> {
    vec![
        format!(":WAV:SOUR CHAN{channel}"),
        ":WAV:MODE RAW".to_string(),
        ":WAV:FORM BYTE".to_string(),
    ]
}

/// Commands that ask for points `start..start + count` (0-based; Rigol counts from 1).
pub fn chunk_commands(start: usize, count: usize) -> Vec<String> {
    vec![
        format!(":WAV:STAR {}", start + 1),
        format!(":WAV:STOP {}", start + count),
        ":WAV:DATA?".to_string(),
    ]
}

/// Parse a DS1000Z `:WAV:PRE?` reply. Format 0 is BYTE, 1 WORD (the DS2000 numbers them the
/// other way round: this parser is for the DS1000Z only); ASCII (2) is refused.
pub fn parse_preamble(text: &str) -> Result<Preamble, PreambleError> {
    let fields: Vec<&str> = text.trim().split(',').collect();
    let format = number("format", nth(&fields, 0, "format", text)?)?;
    let encoding = match format as i64 {
        0 if format == 0.0 => SampleEncoding::U8,
        1 if format == 1.0 => SampleEncoding::U16Le,
        _ => {
            return Err(PreambleError::Unsupported {
                field: "format",
                value: fields[0].trim().to_string(),
                hint: "ask for :WAV:FORM BYTE or WORD",
            });
        }
    };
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
            problem: "fields; a DS1000Z preamble has 10",
        });
    }
    Ok(Preamble {
        points,
        encoding,
        // t_i = xorigin + (i - xreference) * xincrement
        t0_s: x_origin - x_reference * x_increment,
        dt_s: x_increment,
        formula: VoltsFormula::Rigol {
            y_increment,
            y_origin,
            y_reference,
        },
        units: "V".to_string(),
        text: text.trim().to_string(),
    })
}

/// The DS1000Z dialect: its commands, and how it waits and reads.
#[derive(Debug, Default)]
pub struct Commands;

/// A DS1000Z behind any transport.
pub type Rigol<T> = ScpiScope<Commands, T>;

impl ScpiDialect for Commands {
    const DIALECT: Dialect = Dialect::Rigol;

    fn channel_commands(channel: u8, setup: &ChannelSetup) -> Vec<String> {
        vec![
            format!(":CHAN{channel}:DISP 1"),
            format!(":CHAN{channel}:SCAL {}", nr3(setup.volts_per_div)),
            format!(":CHAN{channel}:OFFS {}", nr3(setup.offset_v)),
        ]
    }

    fn timebase_commands(timebase: &Timebase) -> Vec<String> {
        vec![
            format!(":TIM:MAIN:SCAL {}", nr3(timebase.seconds_per_div)),
            format!(":TIM:MAIN:OFFS {}", nr3(timebase.delay_s)),
        ]
    }

    fn trigger_commands(trigger: &Trigger) -> Vec<String> {
        let slope = match trigger.slope {
            Slope::Rising => "POS",
            Slope::Falling => "NEG",
        };
        vec![
            ":TRIG:MODE EDGE".to_string(),
            format!(":TRIG:EDG:SOUR CHAN{}", trigger.channel),
            format!(":TRIG:EDG:SLOP {slope}"),
            format!(":TRIG:EDG:LEV {}", nr3(trigger.level_v)),
        ]
    }

    fn averaging_commands(count: u32) -> Vec<String> {
        if count <= 1 {
            vec![":ACQ:TYPE NORM".to_string()]
        } else {
            // The DS1000Z takes powers of two from 2 to 1024.
            let count = count.next_power_of_two().clamp(2, 1024);
            vec![":ACQ:TYPE AVER".to_string(), format!(":ACQ:AVER {count}")]
        }
    }

    fn single_commands() -> Vec<String> {
        vec![":SING".to_string()]
    }

    fn scale_query(channel: u8) -> String {
        format!(":CHAN{channel}:SCAL?")
    }

    fn readback_queries(channel: u8, _trigger_channel: u8) -> ReadbackQueries {
        ReadbackQueries {
            volts_per_div: format!(":CHAN{channel}:SCAL?"),
            offset_v: format!(":CHAN{channel}:OFFS?"),
            seconds_per_div: ":TIM:MAIN:SCAL?".to_string(),
            delay_s: ":TIM:MAIN:OFFS?".to_string(),
            // The DS1000Z's edge trigger has one level, whichever its source.
            trigger_level_v: ":TRIG:EDG:LEV?".to_string(),
            averages: ":ACQ:AVER?".to_string(),
        }
    }

    fn wait_for_trigger<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        timeout: Duration,
    ) -> Result<(), ScopeError> {
        // After :SING the status runs WAIT -> TD -> STOP; STOP means the record is complete.
        poll_until_done(port, ":TRIG:STAT?", timeout, |s| match s {
            "STOP" => Status::Done,
            "WAIT" | "TD" | "RUN" | "AUTO" => Status::Waiting,
            _ => Status::Failed,
        })
    }

    fn read_preamble<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        channel: u8,
    ) -> Result<Preamble, ScopeError> {
        let text = port.query_after(&readout_commands(channel), ":WAV:PRE?")?;
        parse_preamble(&text).map_err(|source| preamble_error(port, Self::DIALECT, source))
    }

    fn read_data<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        _channel: u8,
        preamble: &Preamble,
    ) -> Result<Vec<u8>, ScopeError> {
        let chunk = match preamble.encoding {
            SampleEncoding::U16Le => BYTE_CHUNK_POINTS / 2,
            _ => BYTE_CHUNK_POINTS,
        };
        read_chunks(port, preamble, chunk, false, |port, start, count| {
            send_all(port, &chunk_commands(start, count))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_raw_mode_preamble() {
        let p = parse_preamble("0,2,1200000,1,1.000000e-09,-6.000000e-04,0,4.132813e-03,0,122\n")
            .unwrap();
        assert_eq!(p.points, 1_200_000);
        assert_eq!(p.encoding, SampleEncoding::U8);
        assert_eq!(p.dt_s, 1e-9);
        assert_eq!(p.t0_s, -6e-4);
        assert!((p.formula.volts(132.0) - 10.0 * 4.132813e-3).abs() < 1e-12);
    }

    #[test]
    fn refuses_malformed_preambles_naming_the_field() {
        let cases = [
            ("", "format"),
            ("0,2,1200", "xincrement"),
            ("2,2,1200,1,1e-9,0,0,1e-3,0,127", "format"),
            ("0,2,-5,1,1e-9,0,0,1e-3,0,127", "points"),
            ("0,2,1200,1,0,0,0,1e-3,0,127", "xincrement"),
            ("0,2,1200,1,1e-9,0,0,nan,0,127", "yincrement"),
            ("0,2,1200,1,1e-9,0,0,1e-3,x,127", "yorigin"),
            ("0,2,1200,1,1e-9,0,0,1e-3,0,127,9", "preamble"),
            ("0,2,1e12,1,1e-9,0,0,1e-3,0,127", "points"),
        ];
        for (text, field) in cases {
            let err = parse_preamble(text).unwrap_err();
            assert!(err.to_string().contains(field), "{text:?}: {err}");
        }
    }

    #[test]
    fn chunks_count_from_one_and_averaging_takes_powers_of_two() {
        assert_eq!(
            chunk_commands(250_000, 250_000),
            [":WAV:STAR 250001", ":WAV:STOP 500000", ":WAV:DATA?"]
        );
        assert_eq!(Commands::averaging_commands(1), [":ACQ:TYPE NORM"]);
        assert_eq!(
            Commands::averaging_commands(5),
            [":ACQ:TYPE AVER", ":ACQ:AVER 8"]
        );
        assert_eq!(Commands::averaging_commands(5000)[1], ":ACQ:AVER 1024");
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,120}") {
            let _ = parse_preamble(&text);
        }
    }
}
