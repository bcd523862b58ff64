//! Siglent SDS X-E: commands, the preamble (from the binary wave descriptor, or from text
//! queries where the descriptor cannot be trusted), and the driver.
//!
//! The codes are signed bytes with volts = code * vdiv / 25 - offset, and the first point is at
//! trdl - tdiv * 14 / 2 (docs/instruments.md; the X-E programming guide's `WF?` example). Data comes
//! from `C1:WF? DAT2` as `C1:WF DAT2,#9...` followed by two newlines; `WFSU SP,0,NP,n,FP,first`
//! picks the window, so long records are read in chunks. (The SDS2000X Plus and later speak a
//! Keysight-like `:WAVeform` dialect instead.)
//!
//! The scale: `C1:WF? DESC` answers in one round trip with the 346-byte `WAVEDESC` block
//! (LeCroy's layout, [`super::wavedesc`]), which holds the gain, offset, sample interval, time
//! of the first point and point count of the record itself. The X-E answers it (eez-open/studio
//! issue 39 reads DESC, TIME and DAT2 from an SDS1104X-E/1204X-E; libsigrok's X-E support reads
//! the same block's lengths at offsets 36 and 60 through `WF? ALL`). The text route is the one
//! the programming guide prints: `C1:VDIV?`, `C1:OFST?`, `TDIV?`, `TRDL?`, `SARA?`, plus
//! `SANU? C1` for the point count the chunks are planned from: six round trips. It is kept for
//! a scope whose descriptor does not agree with its own `VDIV?`/`OFST?` (checked once per
//! connection: no source says which meaning of `VERTICAL_GAIN` a given X-E firmware uses, and
//! Siglent's later generations changed it) or that sends an empty descriptor.
//!
//! Not used: a compound query (`C1:VDIV?;OFST?`), which no Siglent X-E document or client
//! shows; and several queries sent before reading (IEEE 488.2 lets a device answer a query left
//! unread with a Query INTERRUPTED error and a cleared output queue).

use super::fields::{PreambleError, number, points, positive};
use super::poll::{Status, poll_until_done};
use super::scpi_scope::{ReadbackQueries, ScpiDialect, ScpiScope};
use super::wavedesc::{self, WAVEDESC_LEN, WaveDesc};
use super::{
    ChannelSetup, Dialect, Preamble, SampleEncoding, ScopeError, Slope, Timebase, Trigger,
    VoltsFormula, nr3, preamble_error, read_chunks, send_all,
};
use crate::device::scpi::ScpiPort;
use crate::device::transport::Transport;
use std::time::Duration;

/// Horizontal divisions on an X-E screen.
pub const HORIZONTAL_DIVS: f64 = 14.0;

/// Points asked for per `C1:WF? DAT2`: a bounded buffer per read, not a documented maximum.
pub const CHUNK_POINTS: usize = 1_000_000;

/// Averaging counts the X-E offers.
const AVERAGE_COUNTS: [u32; 8] = [4, 16, 32, 64, 128, 256, 512, 1024];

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

/// Ask for the descriptor of the whole record: `WFSU` first, because the descriptor describes
/// the window the last `WFSU` chose (the last chunk of the readout before), not the record.
pub fn descriptor_commands(channel: u8) -> Vec<String> {
    vec![
        "WFSU SP,0,NP,0,FP,0".to_string(),
        format!("C{channel}:WF? DESC"),
    ]
}

/// The preamble a parsed descriptor gives: the vendor's formula with vdiv = gain * 25 (the
/// template's volts = gain * code - offset is the same formula), the time axis as sent.
pub fn preamble_from_descriptor(desc: &WaveDesc) -> Preamble {
    let gain = f64::from(desc.vertical_gain);
    let offset = f64::from(desc.vertical_offset);
    let dt = f64::from(desc.horiz_interval);
    Preamble {
        points: desc.points,
        encoding: SampleEncoding::I8,
        t0_s: desc.horiz_offset,
        dt_s: dt,
        formula: VoltsFormula::Siglent {
            volts_per_div: gain * super::SIGLENT_CODES_PER_DIV,
            offset_v: offset,
        },
        units: "V".to_string(),
        text: format!(
            "WAVEDESC C{}: WAVE_ARRAY_COUNT {}, VERTICAL_GAIN {gain:e} V, VERTICAL_OFFSET {offset:e} V, HORIZ_INTERVAL {dt:e} s, HORIZ_OFFSET {:e} s",
            desc.channel, desc.points, desc.horiz_offset
        ),
    }
}

/// Whether the descriptor's scale agrees with the scope's own `VDIV?` and `OFST?` (three
/// significant digits in the text replies): the vertical scale within 0.5%, the offset within a
/// hundredth of a division.
pub fn descriptor_agrees(desc: &WaveDesc, volts_per_div: f64, offset_v: f64) -> bool {
    let vdiv = f64::from(desc.vertical_gain) * super::SIGLENT_CODES_PER_DIV;
    (vdiv - volts_per_div).abs() <= 5e-3 * volts_per_div
        && (f64::from(desc.vertical_offset) - offset_v).abs() <= 1e-2 * volts_per_div
}

/// The value of a reply to one of the text queries, its header checked (`C1:VDV 5.00E-01V`,
/// `C1:OFST -1.00E-01V`): a reply to another query is refused, not taken for this one.
pub fn header_value<'a>(reply: &'a str, names: &[&str]) -> Result<&'a str, PreambleError> {
    let reply = reply.trim();
    let (header, value) = reply.split_once(' ').unwrap_or((reply, ""));
    let key = header.rsplit(':').next().unwrap_or(header);
    if names.iter().any(|n| key.eq_ignore_ascii_case(n)) {
        Ok(value)
    } else {
        Err(PreambleError::Unsupported {
            field: "reply",
            value: reply.chars().take(40).collect(),
            hint: "expected the reply to C1:VDIV? or C1:OFST?",
        })
    }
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

/// Which preamble route this connection takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum Route {
    /// The descriptor, checked against `VDIV?`/`OFST?` on the first readout.
    #[default]
    Unverified,
    /// The descriptor alone: one round trip.
    Descriptor,
    /// The text queries: the descriptor disagreed with them, or the scope sent none.
    Text,
}

/// The SDS X-E dialect: its commands, and the preamble route this connection has settled on.
#[derive(Debug, Default)]
pub struct Commands {
    route: Route,
}

/// An SDS X-E scope behind any transport.
pub type Siglent<T> = ScpiScope<Commands, T>;

impl Commands {
    /// The six text queries, one round trip each.
    fn text_preamble<T: Transport>(
        port: &mut ScpiPort<T>,
        channel: u8,
    ) -> Result<Preamble, ScopeError> {
        let mut text = String::new();
        for query in preamble_queries(channel) {
            text.push_str(&port.query(&query)?);
            text.push('\n');
        }
        parse_preamble(&text).map_err(|source| preamble_error(port, Dialect::Siglent, source))
    }

    /// `C{n}:WF? DESC`, parsed; `None` when the scope answers with an empty block (no
    /// descriptor to give). Any other failure is an error: a descriptor that cannot be read
    /// is a fault of the link or the instrument, and is reported as one.
    fn descriptor<T: Transport>(
        port: &mut ScpiPort<T>,
        channel: u8,
    ) -> Result<Option<WaveDesc>, ScopeError> {
        port.send_lines(&descriptor_commands(channel))?;
        let what = format!("the wave descriptor (C{channel}:WF? DESC)");
        port.read_until(b'#', 256, &what)?;
        let mut block = Vec::with_capacity(WAVEDESC_LEN);
        // A little room over 346 for a descriptor a later firmware lengthens; never more.
        let n = port.read_block_into(&mut block, 4 * WAVEDESC_LEN, &what)?;
        if n == 0 {
            return Ok(None);
        }
        wavedesc::parse(&block, channel)
            .map(Some)
            .map_err(|source| preamble_error(port, Dialect::Siglent, source))
    }

    /// `VDIV?` and `OFST?` as numbers, each reply's header checked.
    fn vertical_by_text<T: Transport>(
        port: &mut ScpiPort<T>,
        channel: u8,
    ) -> Result<(f64, f64), ScopeError> {
        let vdiv_reply = port.query(&format!("C{channel}:VDIV?"))?;
        let ofst_reply = port.query(&format!("C{channel}:OFST?"))?;
        let parse = || -> Result<(f64, f64), PreambleError> {
            let vdiv = positive(
                "VDIV",
                header_value(&vdiv_reply, &["VDIV", "VDV", "VOLT_DIV"])?,
            )?;
            let ofst = number("OFST", header_value(&ofst_reply, &["OFST", "OFFSET"])?)?;
            Ok((vdiv, ofst))
        };
        parse().map_err(|source| preamble_error(port, Dialect::Siglent, source))
    }
}

impl ScpiDialect for Commands {
    const DIALECT: Dialect = Dialect::Siglent;

    fn channel_commands(channel: u8, setup: &ChannelSetup) -> Vec<String> {
        vec![
            format!("C{channel}:TRA ON"),
            format!("C{channel}:VDIV {}V", nr3(setup.volts_per_div)),
            format!("C{channel}:OFST {}V", nr3(setup.offset_v)),
        ]
    }

    fn timebase_commands(timebase: &Timebase) -> Vec<String> {
        vec![
            format!("TDIV {}S", nr3(timebase.seconds_per_div)),
            format!("TRDL {}S", nr3(timebase.delay_s)),
        ]
    }

    fn trigger_commands(trigger: &Trigger) -> Vec<String> {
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

    fn averaging_commands(count: u32) -> Vec<String> {
        if count <= 1 {
            return vec!["ACQW SAMPLING".to_string()];
        }
        let chosen = AVERAGE_COUNTS
            .into_iter()
            .find(|&n| n >= count)
            .unwrap_or(1024);
        vec![format!("ACQW AVERAGE,{chosen}")]
    }

    fn single_commands() -> Vec<String> {
        vec!["TRMD SINGLE".to_string()]
    }

    fn scale_query(channel: u8) -> String {
        format!("C{channel}:VDIV?")
    }

    fn readback_queries(channel: u8, trigger_channel: u8) -> ReadbackQueries {
        ReadbackQueries {
            volts_per_div: format!("C{channel}:VDIV?"),
            offset_v: format!("C{channel}:OFST?"),
            seconds_per_div: "TDIV?".to_string(),
            delay_s: "TRDL?".to_string(),
            trigger_level_v: format!("C{trigger_channel}:TRLV?"),
            // `ACQW AVERAGE,16`: the count is the last field.
            averages: "ACQW?".to_string(),
        }
    }

    fn wait_for_trigger<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        timeout: Duration,
    ) -> Result<(), ScopeError> {
        poll_until_done(port, "SAST?", timeout, |reply| {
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

    fn read_preamble<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        channel: u8,
    ) -> Result<Preamble, ScopeError> {
        match self.route {
            Route::Text => Self::text_preamble(port, channel),
            Route::Descriptor => match Self::descriptor(port, channel)? {
                Some(desc) => Ok(preamble_from_descriptor(&desc)),
                // It sent one before: an empty one now is the instrument going wrong.
                None => Err(preamble_error(
                    port,
                    Dialect::Siglent,
                    PreambleError::Missing {
                        field: "WAVEDESC",
                        count: 0,
                        text: "an empty block, after a descriptor on an earlier readout".into(),
                    },
                )),
            },
            Route::Unverified => {
                let Some(desc) = Self::descriptor(port, channel)? else {
                    self.route = Route::Text;
                    return Self::text_preamble(port, channel);
                };
                let (vdiv, ofst) = Self::vertical_by_text(port, channel)?;
                if descriptor_agrees(&desc, vdiv, ofst) {
                    self.route = Route::Descriptor;
                    Ok(preamble_from_descriptor(&desc))
                } else {
                    self.route = Route::Text;
                    Self::text_preamble(port, channel)
                }
            }
        }
    }

    fn read_data<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        channel: u8,
        preamble: &Preamble,
    ) -> Result<Vec<u8>, ScopeError> {
        read_chunks(port, preamble, CHUNK_POINTS, true, |port, start, count| {
            send_all(port, &chunk_commands(channel, start, count))
        })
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
        assert_eq!(Commands::averaging_commands(1), ["ACQW SAMPLING"]);
        assert_eq!(Commands::averaging_commands(10), ["ACQW AVERAGE,16"]);
        assert_eq!(Commands::averaging_commands(9999), ["ACQW AVERAGE,1024"]);
    }

    use crate::device::scope::Oscilloscope;
    use crate::device::transport::memory::MemoryTransport;
    use crate::test_support::scripted::ScriptedInstrument;

    /// 0.5 V/div as volts per code, offset -0.1 V, 1400 points at 1 ns from -7 us.
    fn desc(gain: f32) -> WaveDesc {
        WaveDesc {
            points: 1400,
            vertical_gain: gain,
            vertical_offset: -0.1,
            horiz_interval: 1e-9,
            horiz_offset: -7e-6,
            channel: 1,
        }
    }

    fn desc_reply(d: &WaveDesc) -> Vec<u8> {
        let mut r = b"C1:WF DESC,#9000000346".to_vec();
        r.extend_from_slice(&wavedesc::encode(d, 0, "SDS1202X-E"));
        r.extend_from_slice(b"\n\n");
        r
    }

    fn driver(replies: Vec<Vec<u8>>) -> Siglent<MemoryTransport<ScriptedInstrument>> {
        let mut script = ScriptedInstrument::new();
        for r in replies {
            script.queue_reply(r);
        }
        Siglent::new(MemoryTransport::new(script, "scripted"))
    }

    fn sent(scope: &Siglent<MemoryTransport<ScriptedInstrument>>) -> String {
        String::from_utf8_lossy(&scope.port().transport().instrument().received).into_owned()
    }

    #[test]
    fn the_descriptor_gives_the_vendor_formula_and_the_time_axis() {
        let p = preamble_from_descriptor(&desc(0.02));
        assert_eq!(p.points, 1400);
        assert_eq!(p.t0_s, -7e-6);
        assert_eq!(p.dt_s, f64::from(1e-9f32));
        // code 50 at 0.5 V/div and offset -0.1 V: 50 * 0.5 / 25 + 0.1, to f32 precision.
        assert!((p.formula.volts(50.0) - 1.1).abs() < 1e-6);
        assert!(p.text.contains("VERTICAL_GAIN"));
    }

    #[test]
    fn the_descriptor_must_agree_with_vdiv_and_ofst() {
        assert!(descriptor_agrees(&desc(0.02), 0.5, -0.1));
        // A firmware that writes volts per division there (as the SDS2000X Plus does) would
        // read 25 times too large: refused.
        assert!(!descriptor_agrees(&desc(0.5), 0.5, -0.1));
        assert!(!descriptor_agrees(&desc(0.02), 0.5, 0.0));
        assert!(header_value("C1:VDV 5.00E-01V", &["VDIV", "VDV"]).is_ok());
        let err = header_value("C1:OFST -1.00E-01V", &["VDIV", "VDV"]).unwrap_err();
        assert!(err.to_string().contains("OFST"), "{err}");
    }

    #[test]
    fn a_checked_descriptor_is_one_round_trip_from_the_second_readout_on() {
        let d = desc(0.02);
        let mut scope = driver(vec![
            desc_reply(&d),
            b"C1:VDV 5.00E-01V\n".to_vec(),
            b"C1:OFST -1.00E-01V\n".to_vec(),
            desc_reply(&d),
        ]);
        let first = scope.read_preamble(1).unwrap();
        assert_eq!(
            sent(&scope),
            "WFSU SP,0,NP,0,FP,0\nC1:WF? DESC\nC1:VDIV?\nC1:OFST?\n"
        );
        let second = scope.read_preamble(1).unwrap();
        assert_eq!(first, second);
        assert!(sent(&scope).ends_with("C1:OFST?\nWFSU SP,0,NP,0,FP,0\nC1:WF? DESC\n"));
    }

    #[test]
    fn a_descriptor_that_disagrees_or_is_empty_means_the_text_queries() {
        let text_replies = || {
            GOOD.lines()
                .map(|l| format!("{l}\n").into_bytes())
                .collect::<Vec<_>>()
        };
        // Gain in volts per division: the text queries' scale wins, now and on the next readout.
        let mut replies = vec![
            desc_reply(&desc(0.5)),
            b"C1:VDV 5.00E-01V\n".to_vec(),
            b"C1:OFST -1.00E-01V\n".to_vec(),
        ];
        replies.extend(text_replies());
        replies.extend(text_replies());
        let mut scope = driver(replies);
        let expected = parse_preamble(GOOD).unwrap();
        assert_eq!(scope.read_preamble(1).unwrap(), expected);
        assert_eq!(scope.read_preamble(1).unwrap(), expected);
        assert_eq!(sent(&scope).matches("WF? DESC").count(), 1);
        // An empty descriptor: straight to the text queries.
        let mut replies = vec![b"C1:WF DESC,#9000000000\n\n".to_vec()];
        replies.extend(text_replies());
        let mut scope = driver(replies);
        assert_eq!(scope.read_preamble(1).unwrap(), expected);
    }

    #[test]
    fn a_bad_descriptor_is_a_clear_error_not_a_silent_fallback() {
        let mut bytes = desc_reply(&desc(0.02));
        bytes[22 + 116..22 + 120].copy_from_slice(&0i32.to_le_bytes());
        let mut scope = driver(vec![bytes]);
        let err = scope.read_preamble(1).unwrap_err().to_string();
        assert!(
            err.contains("WAVE_ARRAY_COUNT") && err.contains("scripted"),
            "{err}"
        );
        // A reply to VDIV? that is not one (a repeated OFST?) is refused by its header.
        let mut scope = driver(vec![
            desc_reply(&desc(0.02)),
            b"C1:OFST -1.00E-01V\n".to_vec(),
            b"C1:OFST -1.00E-01V\n".to_vec(),
        ]);
        let err = scope.read_preamble(1).unwrap_err().to_string();
        assert!(err.contains("OFST"), "{err}");
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,160}") {
            let _ = parse_preamble(&text);
        }
    }
}
