//! Tektronix (TDS/DPO/MSO): commands, the `WFMOutpre?` parser, and the driver.
//!
//! The driver turns on long headers (`HEADer 1`, `VERBose 1`) so `WFMOutpre?` answers with named
//! fields (`:WFMOUTPRE:BYT_NR 1;BIT_NR 8;ENCDG BINARY;...`) whose order differs between families;
//! value = (code - YOFf) * YMUlt + YZEro and t_i = XZEro + (i - PT_Off) * XINcr. The record is
//! read with `DATa:STARt`/`DATa:STOP`/`CURVe?` in chunks; single-sequence completion is awaited
//! with `*OPC?` (docs/instruments.md, SCPI waveform readout).

use super::fields::{PreambleError, number, points, positive};
use super::scpi_scope::{ReadbackQueries, ScpiDialect, ScpiScope};
use super::{
    ChannelSetup, Dialect, Preamble, SampleEncoding, ScopeError, Slope, Timebase, Trigger,
    VoltsFormula, nr3, preamble_error, read_chunks, send_all,
};
use crate::device::scpi::{ScpiError, ScpiPort};
use crate::device::transport::Transport;
use std::time::Duration;

/// Points asked for per `CURVe?`: a bounded buffer per read, not a documented maximum.
pub const CHUNK_POINTS: usize = 1_000_000;

pub fn readout_commands(channel: u8) -> Vec<String> {
    vec![
        "HEADer 1".to_string(),
        "VERBose 1".to_string(),
        format!("DATa:SOUrce CH{channel}"),
        "DATa:ENCdg RIBinary".to_string(),
        "DATa:WIDth 1".to_string(),
        // The whole record: the scope clips STOP to its record length, and NR_PT then counts it.
        "DATa:STARt 1".to_string(),
        "DATa:STOP 1000000000".to_string(),
    ]
}

pub fn chunk_commands(start: usize, count: usize) -> Vec<String> {
    vec![
        format!("DATa:STARt {}", start + 1),
        format!("DATa:STOP {}", start + count),
        "CURVe?".to_string(),
    ]
}

/// Split on `;` outside double quotes (WFID is a quoted string that may hold anything).
fn split_fields(text: &str) -> Vec<&str> {
    let mut fields = Vec::new();
    let mut quoted = false;
    let mut start = 0;
    for (i, c) in text.char_indices() {
        match c {
            '"' => quoted = !quoted,
            ';' if !quoted => {
                fields.push(&text[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    fields.push(&text[start..]);
    fields
}

/// Parse a long-header `WFMOutpre?` reply.
pub fn parse_preamble(text: &str) -> Result<Preamble, PreambleError> {
    let mut named: Vec<(String, &str)> = Vec::new();
    for field in split_fields(text.trim()) {
        let field = field.trim();
        if field.is_empty() {
            continue;
        }
        let Some((key, value)) = field.split_once(' ') else {
            return Err(PreambleError::Unsupported {
                field: "preamble",
                value: field.chars().take(40).collect(),
                hint: "expected NAME VALUE fields; send HEADer 1 and VERBose 1 first",
            });
        };
        let key = key.rsplit(':').next().unwrap_or(key).to_ascii_uppercase();
        named.push((key, value.trim()));
    }
    let get = |name: &'static str| {
        named
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| *v)
            .ok_or(PreambleError::Missing {
                field: name,
                count: named.len(),
                text: text.chars().take(200).collect(),
            })
    };
    let unquote = |v: &str| v.trim_matches('"').to_string();
    let encoding_name = get("ENCDG")?.to_ascii_uppercase();
    if !encoding_name.starts_with("BIN") {
        return Err(PreambleError::Unsupported {
            field: "ENCDG",
            value: encoding_name,
            hint: "the driver reads DATa:ENCdg RIBinary",
        });
    }
    let bytes = get("BYT_NR")?;
    let format = get("BN_FMT")?.to_ascii_uppercase();
    let encoding = match (bytes, format.as_str()) {
        ("1", "RI") => SampleEncoding::I8,
        ("2", "RI") => match get("BYT_OR")?.to_ascii_uppercase().as_str() {
            "MSB" => SampleEncoding::I16Be,
            other => {
                return Err(PreambleError::Unsupported {
                    field: "BYT_OR",
                    value: other.to_string(),
                    hint: "the driver reads MSB-first words",
                });
            }
        },
        _ => {
            return Err(PreambleError::Unsupported {
                field: "BYT_NR",
                value: format!("{bytes} {format}"),
                hint: "the driver reads 1- or 2-byte signed integers (RI)",
            });
        }
    };
    let points = points("NR_PT", get("NR_PT")?)?;
    let x_increment = positive("XINCR", get("XINCR")?)?;
    let x_zero = number("XZERO", get("XZERO")?)?;
    let point_offset = number("PT_OFF", get("PT_OFF")?)?;
    let y_mult = positive("YMULT", get("YMULT")?)?;
    let y_off = number("YOFF", get("YOFF")?)?;
    let y_zero = number("YZERO", get("YZERO")?)?;
    let units = get("YUNIT")
        .map(unquote)
        .unwrap_or_else(|_| "V".to_string());
    Ok(Preamble {
        points,
        encoding,
        t0_s: x_zero - point_offset * x_increment,
        dt_s: x_increment,
        formula: VoltsFormula::Tektronix {
            y_mult,
            y_off,
            y_zero,
        },
        units,
        text: text.trim().to_string(),
    })
}

/// The Tektronix dialect: its commands, and how it waits and reads.
#[derive(Debug, Default)]
pub struct Commands;

/// A Tektronix scope behind any transport.
pub type Tektronix<T> = ScpiScope<Commands, T>;

impl ScpiDialect for Commands {
    const DIALECT: Dialect = Dialect::Tektronix;

    fn channel_commands(channel: u8, setup: &ChannelSetup) -> Vec<String> {
        vec![
            format!("SELect:CH{channel} ON"),
            format!("CH{channel}:SCAle {}", nr3(setup.volts_per_div)),
            format!("CH{channel}:OFFSet {}", nr3(setup.offset_v)),
        ]
    }

    fn timebase_commands(timebase: &Timebase) -> Vec<String> {
        vec![
            format!("HORizontal:SCAle {}", nr3(timebase.seconds_per_div)),
            "HORizontal:DELay:MODe ON".to_string(),
            format!("HORizontal:DELay:TIMe {}", nr3(timebase.delay_s)),
        ]
    }

    fn trigger_commands(trigger: &Trigger) -> Vec<String> {
        let slope = match trigger.slope {
            Slope::Rising => "RISe",
            Slope::Falling => "FALL",
        };
        vec![
            "TRIGger:A:TYPe EDGE".to_string(),
            format!("TRIGger:A:EDGE:SOUrce CH{}", trigger.channel),
            format!("TRIGger:A:EDGE:SLOpe {slope}"),
            format!(
                "TRIGger:A:LEVel:CH{} {}",
                trigger.channel,
                nr3(trigger.level_v)
            ),
        ]
    }

    fn averaging_commands(count: u32) -> Vec<String> {
        if count <= 1 {
            vec!["ACQuire:MODe SAMple".to_string()]
        } else {
            vec![
                "ACQuire:MODe AVErage".to_string(),
                format!("ACQuire:NUMAVg {}", count.clamp(2, 10240)),
            ]
        }
    }

    fn single_commands() -> Vec<String> {
        vec![
            "ACQuire:STOPAfter SEQuence".to_string(),
            "ACQuire:STATE ON".to_string(),
        ]
    }

    fn scale_query(channel: u8) -> String {
        format!("CH{channel}:SCAle?")
    }

    fn readback_queries(channel: u8, trigger_channel: u8) -> ReadbackQueries {
        ReadbackQueries {
            volts_per_div: format!("CH{channel}:SCAle?"),
            offset_v: format!("CH{channel}:OFFSet?"),
            seconds_per_div: "HORizontal:SCAle?".to_string(),
            delay_s: "HORizontal:DELay:TIMe?".to_string(),
            trigger_level_v: format!("TRIGger:A:LEVel:CH{trigger_channel}?"),
            averages: "ACQuire:NUMAVg?".to_string(),
        }
    }

    fn wait_for_trigger<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        timeout: Duration,
    ) -> Result<(), ScopeError> {
        // *OPC? answers only when the sequence is complete: wait for it with the caller's
        // timeout, then put the transport's own back.
        let usual = port.transport().timeout();
        let io = |e: std::io::Error, port: &ScpiPort<T>| ScpiError::Io {
            device: port.describe(),
            action: "setting the timeout".to_string(),
            source: e,
        };
        port.transport_mut()
            .set_timeout(timeout)
            .map_err(|e| io(e, port))?;
        let reply = port.query("*OPC?");
        port.transport_mut()
            .set_timeout(usual)
            .map_err(|e| io(e, port))?;
        match reply {
            Ok(r) if r.trim().rsplit(' ').next() == Some("1") => Ok(()),
            Ok(r) => Err(ScopeError::AcquisitionFailed {
                device: port.describe(),
                status: r,
            }),
            Err(ScpiError::Timeout { device, .. }) => Err(ScopeError::TriggerTimeout {
                device,
                waited: timeout,
            }),
            Err(e) => Err(e.into()),
        }
    }

    fn read_preamble<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        channel: u8,
    ) -> Result<Preamble, ScopeError> {
        let text = port.query_after(&readout_commands(channel), "WFMOutpre?")?;
        parse_preamble(&text).map_err(|source| preamble_error(port, Self::DIALECT, source))
    }

    fn read_data<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        _channel: u8,
        preamble: &Preamble,
    ) -> Result<Vec<u8>, ScopeError> {
        // With long headers on, CURVe? answers `:CURVE #...`: skip to the block.
        read_chunks(port, preamble, CHUNK_POINTS, true, |port, s, n| {
            send_all(port, &chunk_commands(s, n))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = ":WFMOUTPRE:BYT_NR 1;BIT_NR 8;ENCDG BINARY;BN_FMT RI;BYT_OR MSB;WFID \"Ch1, DC coupling; odd, 100.0mV/div\";NR_PT 10000;PT_FMT Y;XUNIT \"s\";XINCR 4.0000E-9;XZERO -20.0000E-6;PT_OFF 0;YUNIT \"V\";YMULT 4.0000E-3;YOFF 0.0E+0;YZERO 1.0E-1";

    #[test]
    fn parses_named_fields_with_a_quoted_semicolon() {
        let p = parse_preamble(GOOD).unwrap();
        assert_eq!(p.points, 10_000);
        assert_eq!(p.encoding, SampleEncoding::I8);
        assert_eq!(p.t0_s, -20e-6);
        assert_eq!(p.units, "V");
        assert!((p.formula.volts(-25.0) - 0.0).abs() < 1e-12);
    }

    #[test]
    fn refuses_malformed_preambles_naming_the_field() {
        for (text, field) in [
            (GOOD.replace("ENCDG BINARY", "ENCDG ASCII"), "ENCDG"),
            (GOOD.replace("BYT_NR 1", "BYT_NR 4"), "BYT_NR"),
            (GOOD.replace("NR_PT 10000;", ""), "NR_PT"),
            (GOOD.replace("YMULT 4.0000E-3", "YMULT 0"), "YMULT"),
            (GOOD.replace("XZERO -20.0000E-6", "XZERO x"), "XZERO"),
            ("1;8;BINARY;RI;MSB".to_string(), "HEADer"),
        ] {
            let err = parse_preamble(&text).unwrap_err();
            assert!(err.to_string().contains(field), "{text:?}: {err}");
        }
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
            let _ = parse_preamble(&text);
        }
    }
}
