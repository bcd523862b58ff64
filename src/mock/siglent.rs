//! The Siglent SDS X-E dialect of the mock scope; replies carry short headers, as the X-E's do.
//! `Cn:WF? DESC` answers the 346-byte wave descriptor in the scope's layout (little endian,
//! the template's meanings: volts per code, offset, interval, first point's time), describing
//! the window the last `WFSU` chose, as the template says `WAVE_ARRAY_1` does.

use super::header::Command;
use super::output::SharedCodes;
use super::panel::{self, Entry, Kind};
use super::state::{AcquireType, Acquisition, State};
use super::{Output, Scale, number_arg, scale_setting, setting};
use crate::device::scope::wavedesc::{self, WaveDesc};
use crate::device::scope::{SIGLENT_CODES_PER_DIV, VoltsFormula};
use std::sync::Arc;

/// The model this mock says it is in `*IDN?`, which the descriptor names too.
const MODEL: &str = "SDS1202X-E";

/// `Cn:WF? DAT2`-style arguments and `WFSU SP,0,NP,n,FP,f`: the value after `key`.
fn field(args: &str, key: &str) -> Option<usize> {
    let parts: Vec<&str> = args.split(',').map(str::trim).collect();
    let at = parts.iter().position(|p| p.eq_ignore_ascii_case(key))?;
    parts.get(at + 1)?.parse().ok()
}

/// Settings kept and reported but not modelled in the signal; the X-E answers with the
/// header it was asked (`C1:TRSL POS`).
const PANEL: &[Entry] = &[
    Entry {
        pattern: "C#:TRA",
        kind: Kind::Flag {
            default: false,
            on: "ON",
            off: "OFF",
        },
    },
    Entry {
        pattern: "C#:CPL",
        kind: Kind::Choice(&["D1M", "A1M", "GND"]),
    },
    Entry {
        pattern: "C#:BWL",
        kind: Kind::Flag {
            default: false,
            on: "ON",
            off: "OFF",
        },
    },
    Entry {
        pattern: "C#:ATTN",
        kind: Kind::Number {
            default: 1.0,
            min: 0.1,
            max: 10_000.0,
        },
    },
    Entry {
        pattern: "C#:TRSL",
        kind: Kind::Choice(&["POS", "NEG", "WINDow"]),
    },
    Entry {
        pattern: "C#:TRCP",
        kind: Kind::Choice(&["DC", "AC", "HFREJ", "LFREJ"]),
    },
    Entry {
        pattern: "MSIZ",
        kind: Kind::Choice(&["14M", "7M", "1.4M", "700K", "140K", "70K", "14K", "7K"]),
    },
];

/// A panel setting's reply: the header as asked, then the value.
fn answer(out: &mut Output, c: &Command, value: &str) {
    out.reply(&format!("{} {value}", c.header));
}

pub(super) fn handle(state: &mut State, out: &mut Output, c: &Command) -> bool {
    if let Some(n) = c.matches("C#:VDIV") {
        return scale_setting(c, out, state, Scale::Volts(n), |out, v| {
            out.reply(&format!("C{n}:VDIV {v:E}V"))
        });
    }
    if let Some(n) = c.matches("C#:OFST") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        return setting(c, out, &mut ch.offset_v, |out, v| {
            out.reply(&format!("C{n}:OFST {v:E}V"))
        });
    }
    if c.matches("TDIV").is_some() {
        return scale_setting(c, out, state, Scale::Time, |out, v| {
            out.reply(&format!("TDIV {v:E}S"))
        });
    }
    if c.matches("TRDL").is_some() {
        return setting(c, out, &mut state.delay_s, |out, v| {
            out.reply(&format!("TRDL {v:E}S"))
        });
    }
    if c.matches("SARA").is_some() && c.query {
        let rate = 1.0 / state.dt_s();
        out.reply(&format!("SARA {rate:E}Sa/s"));
        return true;
    }
    if c.matches("SANU").is_some() && c.query {
        let points = state.record_points();
        out.reply(&format!("SANU {points}pts"));
        return true;
    }
    if c.matches("ACQW").is_some() {
        if c.query {
            let mode = match state.acquire_type {
                AcquireType::Average => format!("AVERAGE,{}", state.average_count),
                AcquireType::Peak => "PEAK_DETECT".to_string(),
                AcquireType::HighResolution => "HIGH_RES".to_string(),
                AcquireType::Normal => "SAMPLING".to_string(),
            };
            out.reply(&format!("ACQW {mode}"));
            return true;
        }
        let upper = c.args.to_ascii_uppercase();
        match upper.split_once(',') {
            Some(("AVERAGE", n)) => match n.trim().parse::<u32>() {
                // The X-E's counts, as the driver lists them (no 8).
                Ok(n) if [4, 16, 32, 64, 128, 256, 512, 1024].contains(&n) => {
                    state.set_acquire_type(AcquireType::Average);
                    state.set_average_count(n);
                }
                _ => out.push_error("-224,\"Illegal parameter value; ACQW AVERAGE\"".into()),
            },
            _ if upper.starts_with("SAMPLING") => state.set_acquire_type(AcquireType::Normal),
            _ if upper.starts_with("PEAK_DETECT") => state.set_acquire_type(AcquireType::Peak),
            _ if upper.starts_with("HIGH_RES") => {
                state.set_acquire_type(AcquireType::HighResolution)
            }
            _ => out.push_error("-224,\"Illegal parameter value; ACQW\"".into()),
        }
        return true;
    }
    if let Some(n) = c.matches("C#:TRLV") {
        if state.channel(n).is_none() {
            return false;
        }
        if c.query {
            out.reply(&format!("C{n}:TRLV {:E}V", state.trigger_level_v));
        } else if let Some(v) = number_arg(&c.args) {
            state.trigger_level_v = v;
        }
        return true;
    }
    if let Some(handled) = panel::handle(PANEL, &mut state.panel, out, c, &answer, &|v| {
        format!("{v:E}")
    }) {
        return handled;
    }
    if c.matches("TRSE").is_some() {
        return !c.query;
    }
    if c.matches("TRMD").is_some() || c.matches("ARM").is_some() {
        if c.args.eq_ignore_ascii_case("SINGLE") || c.matches("ARM").is_some() {
            state.arm();
        }
        return true;
    }
    if c.matches("SAST").is_some() && c.query {
        let status = match state.poll() {
            Acquisition::Armed => "SAST Trig'd",
            Acquisition::Stopped => "SAST Stop",
            Acquisition::Idle => "SAST Auto",
        };
        out.reply(status);
        return true;
    }
    if c.matches("WFSU").is_some() {
        let points = field(&c.args, "NP").unwrap_or(0);
        let first = field(&c.args, "FP").unwrap_or(0);
        state.wave_start = first;
        // NP 0 means every point from FP on.
        state.wave_stop = if points == 0 {
            usize::MAX
        } else {
            first.saturating_add(points)
        };
        return true;
    }
    if let Some(n) = c.matches("C#:WF")
        && c.query
    {
        if c.args.eq_ignore_ascii_case("DESC") {
            return descriptor(state, out, n);
        }
        if !c.args.eq_ignore_ascii_case("DAT2") {
            return false;
        }
        let s = &mut *state;
        let stop = s.wave_stop.min(s.record_points());
        let codes = s.codes(n, s.wave_start, stop.saturating_sub(s.wave_start));
        out.reply_block(&format!("C{n}:WF DAT2,"), codes, b"\n\n");
        return true;
    }
    false
}

/// `Cn:WF? DESC`: the descriptor of the current `WFSU` window of channel `n`'s record, framed
/// as `DAT2` is (`Cn:WF DESC,#9000000346`, the block, two newlines).
fn descriptor(state: &mut State, out: &mut Output, n: u8) -> bool {
    let Some(channel) = state.channel(n) else {
        return false;
    };
    let (volts_per_div, offset_v) = (channel.volts_per_div, channel.offset_v);
    // The formula the codes are made with: the descriptor must describe the same numbers.
    debug_assert!(matches!(state.formula(n), VoltsFormula::Siglent { .. }));
    let record = state.record_points();
    let first = state.wave_start.min(record);
    let points = state.wave_stop.min(record).saturating_sub(first);
    let desc = WaveDesc {
        points,
        vertical_gain: (volts_per_div / SIGLENT_CODES_PER_DIV) as f32,
        vertical_offset: offset_v as f32,
        horiz_interval: state.dt_s() as f32,
        horiz_offset: state.t0_s(),
        channel: n,
    };
    let bytes: Arc<[u8]> = Arc::from(&wavedesc::encode(&desc, first, MODEL)[..]);
    let range = 0..bytes.len();
    out.reply_block(
        &format!("C{n}:WF DESC,"),
        SharedCodes { data: bytes, range },
        b"\n\n",
    );
    true
}
