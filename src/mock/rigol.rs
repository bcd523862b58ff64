//! The Rigol DS1000Z dialect of the mock scope: the commands the driver sends, plus the
//! setting queries a person tries first.

use super::header::Command;
use super::state::Acquisition;
use super::state::State;
use super::{Output, Takes, channel_arg, number_arg, setting, ten_field_preamble};
use crate::device::scope::rigol::BYTE_CHUNK_POINTS;

/// Accepts nothing: a mode or a format the mock does not model is simply taken.
fn accept(_: &Command) -> bool {
    true
}

pub(super) fn handle(state: &mut State, out: &mut Output, c: &Command) -> bool {
    let value = number_arg(&c.args);
    let number = |out: &mut Output, v: f64| out.reply(&format!("{v:e}"));
    if let Some(n) = c.matches("CHANnel#:SCALe") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        return setting(c, out, &mut ch.volts_per_div, Takes::Positive, number);
    }
    if let Some(n) = c.matches("CHANnel#:OFFSet") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        return setting(c, out, &mut ch.offset_v, Takes::Any, number);
    }
    if c.matches("CHANnel#:DISPlay").is_some() {
        return accept(c);
    }
    if c.matches("TIMebase:MAIN:SCALe").is_some() {
        return setting(c, out, &mut state.seconds_per_div, Takes::Positive, number);
    }
    if c.matches("TIMebase:MAIN:OFFSet").is_some() {
        return setting(c, out, &mut state.delay_s, Takes::Any, number);
    }
    if c.matches("TRIGger:MODE").is_some()
        || c.matches("TRIGger:EDGe:SOURce").is_some()
        || c.matches("TRIGger:EDGe:SLOPe").is_some()
        || c.matches("TRIGger:EDGe:LEVel").is_some()
        || c.matches("ACQuire:TYPE").is_some()
        || c.matches("WAVeform:MODE").is_some()
        || c.matches("WAVeform:FORMat").is_some()
    {
        if c.matches("ACQuire:TYPE").is_some() && c.args.to_ascii_uppercase().starts_with("NORM") {
            state.averages = 1;
        }
        return accept(c);
    }
    if c.matches("ACQuire:AVERages").is_some() {
        if let Some(v) = value.filter(|v| (1.0..=1024.0).contains(v)) {
            state.averages = v as u32;
        }
        return true;
    }
    if c.matches("SINGle").is_some() {
        state.arm();
        return true;
    }
    if c.matches("STOP").is_some() || c.matches("RUN").is_some() {
        return true;
    }
    if c.matches("TRIGger:STATus").is_some() && c.query {
        let status = match state.poll() {
            Acquisition::Armed => "WAIT",
            Acquisition::Stopped => "STOP",
            Acquisition::Idle => "AUTO",
        };
        out.reply(status);
        return true;
    }
    if c.matches("WAVeform:SOURce").is_some() {
        if let Some(n) = channel_arg(&c.args) {
            state.wave_source = n;
        }
        return true;
    }
    if c.matches("WAVeform:STARt").is_some() {
        if let Some(v) = value.filter(|v| *v >= 1.0) {
            state.wave_start = v as usize - 1;
        }
        return true;
    }
    if c.matches("WAVeform:STOP").is_some() {
        if let Some(v) = value.filter(|v| *v >= 1.0) {
            state.wave_stop = v as usize;
        }
        return true;
    }
    if c.matches("WAVeform:PREamble").is_some() && c.query {
        let Some(text) = ten_field_preamble(state) else {
            return false;
        };
        out.reply(&text);
        return true;
    }
    if c.matches("WAVeform:DATA").is_some() && c.query {
        let s = &mut *state;
        let stop = s.wave_stop.min(s.record_points());
        // The DS1000Z sends at most 250 000 BYTE points per read, whatever the window asks.
        let count = stop.saturating_sub(s.wave_start).min(BYTE_CHUNK_POINTS);
        let codes = s.codes(s.wave_source, s.wave_start, count);
        out.reply_block("", codes, b"\n");
        return true;
    }
    false
}
