//! Siglent SDS X-E: commands, the preamble parser, and the driver.
//!
//! The X-E generation has no text preamble: the scale comes from `C1:VDIV?`, `C1:OFST?`,
//! `TDIV?`, `SARA?`, `TRDL?` and `SANU? C1`, each answered as `HEADER value[unit]`; the codes
//! are signed bytes with volts = code * vdiv / 25 - offset (REFERENCE.md 3). Data comes from
//! `C1:WF? DAT2` as `C1:WF DAT2,#9...` followed by two newlines; `WFSU SP,0,NP,n,FP,first`
//! picks the window, so long records are read in chunks. (The SDS2000X Plus and later speak a
//! Keysight-like `:WAVeform` dialect instead.)

use super::fields::{PreambleError, number, points, positive};
use super::poll::{Status, poll_until_done};
use super::{
    ChannelSetup, Dialect, Oscilloscope, Preamble, SampleEncoding, ScopeError, Slope, Timebase,
    Trigger, VoltsFormula, nr3, read_chunks, send_all,
};
use crate::device::scpi::{Identity, ScpiPort};
use crate::device::transport::Transport;
use std::time::Duration;

/// Horizontal divisions on an X-E screen.
pub const HORIZONTAL_DIVS: f64 = 14.0;

/// Points asked for per `C1:WF? DAT2`: a bounded buffer per read, not a documented maximum.
pub const CHUNK_POINTS: usize = 1_000_000;

/// Averaging counts the X-E offers.
const AVERAGE_COUNTS: [u32; 8] = [4, 16, 32, 64, 128, 256, 512, 1024];

pub fn channel_commands(channel: u8, setup: &ChannelSetup) -> Vec<String> {
    vec![
        format!("C{channel}:TRA ON"),
        format!("C{channel}:VDIV {}V", nr3(setup.volts_per_div)),
        format!("C{channel}:OFST {}V", nr3(setup.offset_v)),
    ]
}

pub fn timebase_commands(timebase: &Timebase) -> Vec<String> {
    vec![
        format!("TDIV {}S", nr3(timebase.seconds_per_div)),
        format!("TRDL {}S", nr3(timebase.delay_s)),
    ]
}

pub fn trigger_commands(trigger: &Trigger) -> Vec<String> {
    let c = trigger.channel;
    let slope = match trigger.slope {
        Slope::Rising => "POS",
        Slope::Falling => "NEG",
    };
    vec![
        format!("TRSE EDGE,SR,C{c},HT,OFF"),
        format!("C{c}:TRSL {slope}"),
        format!("C{c}:TRLV {}V", nr3(trigger.level_v)),
    ]
}

pub fn averaging_commands(count: u32) -> Vec<String> {
    if count <= 1 {
        return vec!["ACQW SAMPLING".to_string()];
    }
    let chosen = AVERAGE_COUNTS
        .into_iter()
        .find(|&n| n >= count)
        .unwrap_or(1024);
    vec![format!("ACQW AVERAGE,{chosen}")]
}

/// The queries whose replies make up the preamble, in order.
pub fn preamble_queries(channel: u8) -> Vec<String> {
    vec![
        format!("C{channel}:VDIV?"),
        format!("C{channel}:OFST?"),
        "TDIV?".to_string(),
        "SARA?".to_string(),
        "TRDL?".to_string(),
        format!("SANU? C{channel}"),
    ]
}

pub fn chunk_commands(channel: u8, start: usize, count: usize) -> Vec<String> {
    vec![
        format!("WFSU SP,0,NP,{count},FP,{start}"),
        format!("C{channel}:WF? DAT2"),
    ]
}

/// Parse the preamble replies, one per line (`C1:VDIV 5.00E-01V`, ..., `SANU 1.40E+04pts`),
/// in any order; each is recognised by its header.
pub fn parse_preamble(text: &str) -> Result<Preamble, PreambleError> {
    let mut found: [Option<&str>; 6] = [None; 6];
    const NAMES: [&str; 6] = ["VDIV", "OFST", "TDIV", "SARA", "TRDL", "SANU"];
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        let Some((header, value)) = line.split_once(' ') else {
            return Err(PreambleError::NotANumber {
                field: "reply",
                value: line.chars().take(40).collect(),
            });
        };
        let key = header
            .rsplit(':')
            .next()
            .unwrap_or(header)
            .to_ascii_uppercase();
        // The X-E answers C1:VDIV? with the short header VDV.
        let key = if key == "VDV" {
            "VDIV".to_string()
        } else {
            key
        };
        match NAMES.iter().position(|&n| n == key) {
            Some(i) => found[i] = Some(value),
            None => {
                return Err(PreambleError::Unsupported {
                    field: "reply",
                    value: header.chars().take(40).collect(),
                    hint: "expected VDIV, OFST, TDIV, SARA, TRDL or SANU",
                });
            }
        }
    }
    let get = |i: usize| {
        found[i].ok_or(PreambleError::Missing {
            field: NAMES[i],
            count: found.iter().flatten().count(),
            text: text.chars().take(200).collect(),
        })
    };
    let volts_per_div = positive("VDIV", get(0)?)?;
    let offset_v = number("OFST", get(1)?)?;
    let seconds_per_div = positive("TDIV", get(2)?)?;
    let sample_rate_hz = positive("SARA", get(3)?)?;
    let delay_s = number("TRDL", get(4)?)?;
    let points = points("SANU", get(5)?)?;
    Ok(Preamble {
        points,
        encoding: SampleEncoding::I8,
        // The record spans the screen: its first point is half the screen before its centre,
        // and the centre sits `delay` after the trigger.
        t0_s: delay_s - seconds_per_div * HORIZONTAL_DIVS / 2.0,
        dt_s: 1.0 / sample_rate_hz,
        formula: VoltsFormula::Siglent {
            volts_per_div,
            offset_v,
        },
        units: "V".to_string(),
        text: text.trim().to_string(),
    })
}

/// An SDS X-E scope behind any transport.
pub struct Siglent<T> {
    port: ScpiPort<T>,
}

impl<T: Transport> Siglent<T> {
    pub fn new(transport: T) -> Self {
        Siglent {
            port: ScpiPort::new(transport),
        }
    }
}

impl<T: Transport> Oscilloscope for Siglent<T> {
    fn dialect(&self) -> Dialect {
        Dialect::Siglent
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
        super::query_positive(&mut self.port, &format!("C{channel}:VDIV?"))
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
        send_all(&mut self.port, &["TRMD SINGLE".to_string()])
    }
    fn wait_for_trigger(&mut self, timeout: Duration) -> Result<(), ScopeError> {
        poll_until_done(&mut self.port, "SAST?", timeout, |reply| {
            let state = reply
                .rsplit(' ')
                .next()
                .unwrap_or(reply)
                .to_ascii_uppercase();
            match state.as_str() {
                "STOP" => Status::Done,
                "ARM" | "READY" | "TRIG'D" | "AUTO" => Status::Waiting,
                _ => Status::Failed,
            }
        })
    }
    fn read_preamble(&mut self, channel: u8) -> Result<Preamble, ScopeError> {
        let mut text = String::new();
        for query in preamble_queries(channel) {
            text.push_str(&self.port.query(&query)?);
            text.push('\n');
        }
        parse_preamble(&text).map_err(|source| ScopeError::Preamble {
            device: self.port.describe(),
            dialect: Dialect::Siglent,
            source,
        })
    }
    fn read_raw(&mut self, channel: u8) -> Result<(Preamble, Vec<u8>), ScopeError> {
        let preamble = self.read_preamble(channel)?;
        let raw = read_chunks(
            &mut self.port,
            &preamble,
            CHUNK_POINTS,
            true,
            |port, start, count| send_all(port, &chunk_commands(channel, start, count)),
        )?;
        Ok((preamble, raw))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "C1:VDV 5.00E-01V\nC1:OFST -1.00E-01V\nTDIV 5.00E-09S\nSARA 1.00E+09Sa/s\nTRDL 0.00E+00S\nSANU 1.40E+02pts\n";

    #[test]
    fn parses_the_replies_with_units_and_short_headers() {
        let p = parse_preamble(GOOD).unwrap();
        assert_eq!(p.points, 140);
        assert_eq!(p.dt_s, 1e-9);
        assert!((p.t0_s - -35e-9).abs() < 1e-18);
        assert_eq!(p.encoding, SampleEncoding::I8);
        // code 50 at 0.5 V/div and offset -0.1 V: 50 * 0.5 / 25 + 0.1
        assert!((p.formula.volts(50.0) - 1.1).abs() < 1e-12);
    }

    #[test]
    fn refuses_malformed_replies_naming_the_field() {
        let drop = |key: &str| {
            GOOD.lines()
                .filter(|l| !l.contains(key))
                .collect::<Vec<_>>()
                .join("\n")
        };
        for key in ["VDV", "OFST", "TDIV", "SARA", "TRDL", "SANU"] {
            let err = parse_preamble(&drop(key)).unwrap_err();
            let name = if key == "VDV" { "VDIV" } else { key };
            assert!(err.to_string().contains(name), "{key}: {err}");
        }
        for (text, field) in [
            (GOOD.replace("5.00E-09S", "fastS"), "TDIV"),
            (GOOD.replace("1.00E+09", "-1"), "SARA"),
            (GOOD.replace("1.40E+02", "1.5"), "SANU"),
            (format!("{GOOD}BOGUS 1\n"), "BOGUS"),
            (format!("{GOOD}nospace\n"), "nospace"),
        ] {
            let err = parse_preamble(&text).unwrap_err();
            assert!(err.to_string().contains(field), "{text:?}: {err}");
        }
    }

    #[test]
    fn averaging_rounds_up_to_a_count_the_scope_offers() {
        assert_eq!(averaging_commands(1), ["ACQW SAMPLING"]);
        assert_eq!(averaging_commands(10), ["ACQW AVERAGE,16"]);
        assert_eq!(averaging_commands(9999), ["ACQW AVERAGE,1024"]);
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,160}") {
            let _ = parse_preamble(&text);
        }
    }
}
