//! Tektronix (TDS/DPO/MSO): commands, the `WFMOutpre?` parser, and the driver.
//!
//! The driver turns on long headers (`HEADer 1`, `VERBose 1`) so `WFMOutpre?` answers with named
//! fields (`:WFMOUTPRE:BYT_NR 1;BIT_NR 8;ENCDG BINARY;...`) whose order differs between families;
//! value = (code - YOFf) * YMUlt + YZEro and t_i = XZEro + (i - PT_Off) * XINcr. The record is
//! read with `DATa:STARt`/`DATa:STOP`/`CURVe?` in chunks; single-sequence completion is awaited
//! with `*OPC?` (REFERENCE.md 3).

use super::fields::{PreambleError, number, points, positive};
use super::{
    ChannelSetup, Dialect, Oscilloscope, Preamble, SampleEncoding, ScopeError, Slope, Timebase,
    Trigger, VoltsFormula, nr3, read_chunks, send_all,
};
use crate::device::scpi::{Identity, ScpiError, ScpiPort};
use crate::device::transport::Transport;
use std::time::Duration;

/// Points asked for per `CURVe?`: a bounded buffer per read, not a documented maximum.
pub const CHUNK_POINTS: usize = 1_000_000;

pub fn channel_commands(channel: u8, setup: &ChannelSetup) -> Vec<String> {
    vec![
        format!("SELect:CH{channel} ON"),
        format!("CH{channel}:SCAle {}", nr3(setup.volts_per_div)),
        format!("CH{channel}:OFFSet {}", nr3(setup.offset_v)),
    ]
}

pub fn timebase_commands(timebase: &Timebase) -> Vec<String> {
    vec![
        format!("HORizontal:SCAle {}", nr3(timebase.seconds_per_div)),
        "HORizontal:DELay:MODe ON".to_string(),
        format!("HORizontal:DELay:TIMe {}", nr3(timebase.delay_s)),
    ]
}

pub fn trigger_commands(trigger: &Trigger) -> Vec<String> {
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

pub fn averaging_commands(count: u32) -> Vec<String> {
    if count <= 1 {
        vec!["ACQuire:MODe SAMple".to_string()]
    } else {
        vec![
            "ACQuire:MODe AVErage".to_string(),
            format!("ACQuire:NUMAVg {}", count.clamp(2, 10240)),
        ]
    }
}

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

/// A Tektronix scope behind any transport.
pub struct Tektronix<T> {
    port: ScpiPort<T>,
}

impl<T: Transport> Tektronix<T> {
    pub fn new(transport: T) -> Self {
        Tektronix {
            port: ScpiPort::new(transport),
        }
    }
}

impl<T: Transport> Oscilloscope for Tektronix<T> {
    fn dialect(&self) -> Dialect {
        Dialect::Tektronix
    }
    fn describe(&self) -> String {
        self.port.describe()
    }
    fn identify(&mut self) -> Result<Identity, ScopeError> {
        super::identify_over(&mut self.port)
    }
    fn set_channel(&mut self, channel: u8, setup: &ChannelSetup) -> Result<(), ScopeError> {
        send_all(&mut self.port, &channel_commands(channel, setup))
    }
    fn read_volts_per_div(&mut self, channel: u8) -> Result<f64, ScopeError> {
        super::query_positive(&mut self.port, &format!("CH{channel}:SCAle?"))
    }
    fn set_timebase(&mut self, timebase: &Timebase) -> Result<(), ScopeError> {
        send_all(&mut self.port, &timebase_commands(timebase))
    }
    fn set_trigger(&mut self, trigger: &Trigger) -> Result<(), ScopeError> {
        send_all(&mut self.port, &trigger_commands(trigger))
    }
    fn set_averaging(&mut self, count: u32) -> Result<(), ScopeError> {
        send_all(&mut self.port, &averaging_commands(count))
    }
    fn single(&mut self) -> Result<(), ScopeError> {
        send_all(
            &mut self.port,
            &[
                "ACQuire:STOPAfter SEQuence".to_string(),
                "ACQuire:STATE ON".to_string(),
            ],
        )
    }
    fn wait_for_trigger(&mut self, timeout: Duration) -> Result<(), ScopeError> {
        // *OPC? answers only when the sequence is complete: wait for it with the caller's
        // timeout, then put the transport's own back.
        let usual = self.port.transport().timeout();
        let io = |e: std::io::Error, port: &ScpiPort<T>| ScpiError::Io {
            device: port.describe(),
            action: "setting the timeout".to_string(),
            source: e,
        };
        self.port
            .transport_mut()
            .set_timeout(timeout)
            .map_err(|e| io(e, &self.port))?;
        let reply = self.port.query("*OPC?");
        self.port
            .transport_mut()
            .set_timeout(usual)
            .map_err(|e| io(e, &self.port))?;
        match reply {
            Ok(r) if r.trim().rsplit(' ').next() == Some("1") => Ok(()),
            Ok(r) => Err(ScopeError::AcquisitionFailed {
                device: self.port.describe(),
                status: r,
            }),
            Err(ScpiError::Timeout { device, .. }) => Err(ScopeError::TriggerTimeout {
                device,
                waited: timeout,
            }),
            Err(e) => Err(e.into()),
        }
    }
    fn read_preamble(&mut self, channel: u8) -> Result<Preamble, ScopeError> {
        let text = self
            .port
            .query_after(&readout_commands(channel), "WFMOutpre?")?;
        parse_preamble(&text).map_err(|source| ScopeError::Preamble {
            device: self.port.describe(),
            dialect: Dialect::Tektronix,
            source,
        })
    }
    fn read_raw(&mut self, channel: u8) -> Result<(Preamble, Vec<u8>), ScopeError> {
        let preamble = self.read_preamble(channel)?;
        // With long headers on, CURVe? answers `:CURVE #...`: skip to the block.
        let raw = read_chunks(
            &mut self.port,
            &preamble,
            CHUNK_POINTS,
            true,
            |port, s, n| send_all(port, &chunk_commands(s, n)),
        )?;
        Ok((preamble, raw))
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
