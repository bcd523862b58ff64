//! The Siglent SDS X-E dialect of the mock scope; replies carry short headers, as the X-E's do.
//! `Cn:WF? DESC` answers the 346-byte wave descriptor in the scope's layout (little endian,
//! the template's meanings: volts per code, offset, interval, first point's time), describing
//! the window the last `WFSU` chose, as the template says `WAVE_ARRAY_1` does.

use super::header::Command;
use super::output::SharedCodes;
use super::state::Acquisition;
use super::state::State;
use super::{Output, Takes, setting};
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

pub(super) fn handle(state: &mut State, out: &mut Output, c: &Command) -> bool {
    if let Some(n) = c.matches("C#:VDIV") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        return setting(c, out, &mut ch.volts_per_div, Takes::Positive, |out, v| {
            out.reply(&format!("C{n}:VDIV {v:E}V"))
        });
    }
    if let Some(n) = c.matches("C#:OFST") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        return setting(c, out, &mut ch.offset_v, Takes::Any, |out, v| {
            out.reply(&format!("C{n}:OFST {v:E}V"))
        });
    }
    if c.matches("TDIV").is_some() {
        return setting(
            c,
            out,
            &mut state.seconds_per_div,
            Takes::Positive,
            |out, v| out.reply(&format!("TDIV {v:E}S")),
        );
    }
    if c.matches("TRDL").is_some() {
        return setting(c, out, &mut state.delay_s, Takes::Any, |out, v| {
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
        let upper = c.args.to_ascii_uppercase();
        state.averages = match upper.strip_prefix("AVERAGE,") {
            Some(n) => n.trim().parse().unwrap_or(1).clamp(1, 1024),
            None => 1,
        };
        return true;
    }
    if c.matches("C#:TRA").is_some()
        || c.matches("C#:TRSL").is_some()
        || c.matches("C#:TRLV").is_some()
        || c.matches("TRSE").is_some()
    {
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
