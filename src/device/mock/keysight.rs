//! The Keysight InfiniiVision dialect of the mock scope.

use super::header::Command;
use super::state::Acquisition;
use super::state::State;
use super::{Output, number_arg};
use crate::device::scope::VoltsFormula;

pub(super) fn handle(state: &mut State, out: &mut Output, c: &Command) -> bool {
    let value = number_arg(&c.args);
    if let Some(n) = c.matches("CHANnel#:SCALe") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        if c.query {
            let v = ch.volts_per_div;
            out.reply(&format!("{v:+e}"));
        } else if let Some(v) = value.filter(|v| *v > 0.0) {
            ch.volts_per_div = v;
        }
        return true;
    }
    if let Some(n) = c.matches("CHANnel#:OFFSet") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        if c.query {
            let v = ch.offset_v;
            out.reply(&format!("{v:+e}"));
        } else if let Some(v) = value {
            ch.offset_v = v;
        }
        return true;
    }
    if c.matches("TIMebase:SCALe").is_some() {
        if c.query {
            let v = state.seconds_per_div;
            out.reply(&format!("{v:+e}"));
        } else if let Some(v) = value.filter(|v| *v > 0.0) {
            state.seconds_per_div = v;
        }
        return true;
    }
    if c.matches("TIMebase:POSition").is_some() {
        if c.query {
            let v = state.delay_s;
            out.reply(&format!("{v:+e}"));
        } else if let Some(v) = value {
            state.delay_s = v;
        }
        return true;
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
        let arg = c.args.to_ascii_uppercase();
        if let Some(n) = arg
            .strip_prefix("CHANNEL")
            .or_else(|| arg.strip_prefix("CHAN"))
            .and_then(|d| d.parse::<u8>().ok())
            .filter(|n| (1..=4).contains(n))
        {
            state.wave_source = n;
        }
        return true;
    }
    if c.matches("WAVeform:PREamble").is_some() && c.query {
        let s = &*state;
        let VoltsFormula::Keysight {
            y_increment,
            y_origin,
            y_reference,
        } = s.formula(s.wave_source)
        else {
            return false;
        };
        let text = format!(
            "+0,+0,+{},+1,{:+e},{:+e},+0,{y_increment:+e},{y_origin:+e},+{y_reference}",
            s.record_points(),
            s.dt_s(),
            s.t0_s()
        );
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
