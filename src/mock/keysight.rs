//! The Keysight InfiniiVision dialect of the mock scope.

use super::header::Command;
use super::state::Acquisition;
use super::state::State;
use super::{Output, Takes, channel_arg, number_arg, setting, ten_field_preamble};

pub(super) fn handle(state: &mut State, out: &mut Output, c: &Command) -> bool {
    let value = number_arg(&c.args);
    let number = |out: &mut Output, v: f64| out.reply(&format!("{v:+e}"));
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
    if c.matches("TIMebase:SCALe").is_some() {
        return setting(c, out, &mut state.seconds_per_div, Takes::Positive, number);
    }
    if c.matches("TIMebase:POSition").is_some() {
        return setting(c, out, &mut state.delay_s, Takes::Any, number);
    }
    for accepted in [
        "CHANnel#:DISPlay",
        "TRIGger:MODE",
        "TRIGger:EDGE:SOURce",
        "TRIGger:EDGE:SLOPe",
        "TRIGger:EDGE:LEVel",
        "WAVeform:FORMat",
        "WAVeform:UNSigned",
        "WAVeform:POINts:MODE",
        "WAVeform:POINts",
        "STOP",
        "RUN",
    ] {
        if c.matches(accepted).is_some() && !c.query {
            return true;
        }
    }
    if c.matches("ACQuire:TYPE").is_some() {
        if c.args.to_ascii_uppercase().starts_with("NORM") {
            state.averages = 1;
        }
        return true;
    }
    if c.matches("ACQuire:COUNt").is_some() {
        if let Some(v) = value.filter(|v| (1.0..=65536.0).contains(v)) {
            state.averages = v as u32;
        }
        return true;
    }
    if c.matches("SINGle").is_some() || c.matches("DIGitize").is_some() {
        state.arm();
        if c.matches("DIGitize").is_some() {
            state.finish();
        }
        return true;
    }
    if c.matches("OPERegister:CONDition").is_some() && c.query {
        let bits = match state.poll() {
            Acquisition::Armed => 8,
            _ => 0,
        };
        out.reply(&format!("+{bits}"));
        return true;
    }
    if c.matches("WAVeform:SOURce").is_some() {
        if let Some(n) = channel_arg(&c.args) {
            state.wave_source = n;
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
        let codes = s.codes(s.wave_source, 0, s.record_points());
        out.reply_block("", codes, b"\n");
        return true;
    }
    false
}
