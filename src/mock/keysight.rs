//! The Keysight InfiniiVision dialect of the mock scope.

use super::header::Command;
use super::panel::{self, Entry, Kind, choose, flag_arg};
use super::state::{AcquireType, Acquisition, State};
use super::{Output, Scale, channel_arg, number_arg, scale_setting, setting, ten_field_preamble};

/// Settings kept and reported but not modelled in the signal.
const PANEL: &[Entry] = &[
    Entry {
        pattern: "CHANnel#:COUPling",
        kind: Kind::Choice(&["DC", "AC"]),
    },
    Entry {
        pattern: "CHANnel#:BWLimit",
        kind: Kind::Flag {
            default: false,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "CHANnel#:IMPedance",
        kind: Kind::Choice(&["ONEMeg", "FIFTy"]),
    },
    Entry {
        pattern: "CHANnel#:PROBe",
        kind: Kind::Number {
            default: 1.0,
            min: 0.001,
            max: 10_000.0,
        },
    },
    Entry {
        pattern: "TIMebase:MODE",
        kind: Kind::Choice(&["MAIN", "WINDow", "XY", "ROLL"]),
    },
    Entry {
        pattern: "TIMebase:REFerence",
        kind: Kind::Choice(&["CENTer", "LEFT", "RIGHt", "CUSTom"]),
    },
    Entry {
        pattern: "TRIGger:MODE",
        kind: Kind::Choice(&["EDGE", "GLITch", "PATTern", "TV", "DELay", "OR", "RUNT"]),
    },
    Entry {
        pattern: "TRIGger:SWEep",
        kind: Kind::Choice(&["AUTO", "NORMal"]),
    },
    Entry {
        pattern: "TRIGger:EDGE:SLOPe",
        kind: Kind::Choice(&["POSitive", "NEGative", "EITHer", "ALTernate"]),
    },
    Entry {
        pattern: "TRIGger:EDGE:COUPling",
        kind: Kind::Choice(&["DC", "AC", "LFReject"]),
    },
    Entry {
        pattern: "WAVeform:FORMat",
        kind: Kind::Choice(&["BYTE", "WORD", "ASCii"]),
    },
    Entry {
        pattern: "WAVeform:UNSigned",
        kind: Kind::Flag {
            default: true,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "WAVeform:POINts:MODE",
        kind: Kind::Choice(&["NORMal", "MAXimum", "RAW"]),
    },
    // What probe the channel has: the mock's input is a bare 1X connection with no probe
    // identification, which ngscopeclient's agilent driver reads (`NONE` or `Unknown`) as
    // "attenuation settable"; the exact word a 3000T gives for a passive probe without an ID
    // we did not find.
    Entry {
        pattern: "CHANnel#:PROBe:ID",
        kind: Kind::Fixed("NONE"),
    },
    // The options installed. The 3000T guide's reply layout we did not find; the mock answers
    // IEEE 488.2's "nothing to report", `0`, which ngscopeclient's agilent driver (it skips
    // `0` entries and adds logic channels only for `MSO`) reads as a DSO without options.
    Entry {
        pattern: "*OPT",
        kind: Kind::Fixed("0"),
    },
];

/// The guide writes the edge trigger's headers `:TRIGger[:EDGE]:SOURce`, `[:EDGE]:SLOPe`,
/// `[:EDGE]:COUPling`: without `EDGE` (as ngscopeclient sends `TRIG:SOUR?` and `TRIG:SLOPE`)
/// they are the same settings, answered through the `EDGE` form.
fn with_edge(c: &Command) -> Option<Command> {
    let leaf = ["SOURce", "SLOPe", "COUPling"]
        .into_iter()
        .find(|leaf| c.matches(&format!("TRIGger:{leaf}")).is_some())?;
    Some(Command {
        header: format!("TRIGGER:EDGE:{}", leaf.to_ascii_uppercase()),
        query: c.query,
        args: c.args.clone(),
    })
}

/// A number as InfiniiVision writes it: signed, `+5.0E-09` in its form (`+5e-9` here).
fn signed(v: f64) -> String {
    format!("{v:+e}")
}

pub(super) fn handle(state: &mut State, out: &mut Output, c: &Command) -> bool {
    if let Some(edge) = with_edge(c) {
        return handle(state, out, &edge);
    }
    let value = number_arg(&c.args);
    let number = |out: &mut Output, v: f64| out.reply(&signed(v));
    if let Some(n) = c.matches("CHANnel#:SCALe") {
        return scale_setting(c, out, state, Scale::Volts(n), number);
    }
    if let Some(n) = c.matches("CHANnel#:OFFSet") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        return setting(c, out, &mut ch.offset_v, number);
    }
    // The full scale of the screen's 8 vertical divisions, as the guide defines it.
    if let Some(n) = c.matches("CHANnel#:RANGe") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        if c.query {
            number(out, ch.volts_per_div * 8.0);
        } else if let Some(v) = value.filter(|v| *v > 0.0) {
            if let Some(e) = state.set_volts_per_div(n, v / 8.0) {
                out.push_error(e);
            }
        } else {
            out.push_error("-224,\"Illegal parameter value; CHANnel:RANGe\"".into());
        }
        return true;
    }
    if let Some(n) = c.matches("CHANnel#:DISPlay") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        if c.query {
            out.reply(if ch.displayed { "1" } else { "0" });
        } else if let Some(on) = flag_arg(&c.args) {
            ch.displayed = on;
        }
        return true;
    }
    if c.matches("TIMebase:SCALe").is_some() {
        return scale_setting(c, out, state, Scale::Time, number);
    }
    if c.matches("TIMebase:RANGe").is_some() {
        let divisions = state.hardware.divisions;
        if c.query {
            number(out, state.seconds_per_div * divisions);
        } else if let Some(v) = value.filter(|v| *v > 0.0) {
            if let Some(e) = state.set_seconds_per_div(v / divisions) {
                out.push_error(e);
            }
        }
        return true;
    }
    if c.matches("TIMebase:POSition").is_some() {
        return setting(c, out, &mut state.delay_s, number);
    }
    if c.matches("TRIGger:EDGE:SOURce").is_some() {
        if c.query {
            out.reply(&format!("CHAN{}", state.trigger_source));
        } else if let Some(n) = channel_arg(&c.args) {
            state.trigger_source = n;
        }
        return true;
    }
    if c.matches("TRIGger:EDGE:LEVel").is_some() || c.matches("TRIGger:LEVel").is_some() {
        return setting(c, out, &mut state.trigger_level_v, number);
    }
    if c.matches("ACQuire:TYPE").is_some() {
        if c.query {
            out.reply(match state.acquire_type {
                AcquireType::Normal => "NORM",
                AcquireType::Average => "AVER",
                AcquireType::Peak => "PEAK",
                AcquireType::HighResolution => "HRES",
            });
        } else {
            match choose(&c.args, &["NORMal", "AVERage", "PEAK", "HRESolution"]) {
                Some("NORMal") => state.set_acquire_type(AcquireType::Normal),
                Some("AVERage") => state.set_acquire_type(AcquireType::Average),
                Some("PEAK") => state.set_acquire_type(AcquireType::Peak),
                Some(_) => state.set_acquire_type(AcquireType::HighResolution),
                None => out.push_error("-224,\"Illegal parameter value; ACQuire:TYPE\"".into()),
            }
        }
        return true;
    }
    if c.matches("ACQuire:COUNt").is_some() {
        if c.query {
            out.reply(&format!("+{}", state.average_count));
        } else {
            match value.filter(|v| (2.0..=65536.0).contains(v)) {
                Some(v) => {
                    state.set_average_count(v as u32);
                }
                None => out.push_error("-222,\"Data out of range; ACQuire:COUNt\"".into()),
            }
        }
        return true;
    }
    if c.matches("ACQuire:SRATe").is_some() && c.query {
        number(out, 1.0 / state.dt_s());
        return true;
    }
    // The points the hardware acquires: the record's (NR1, as `:WAV:POIN?`).
    if c.matches("ACQuire:POINts").is_some() && c.query {
        out.reply(&format!("+{}", state.record_points()));
        return true;
    }
    if c.matches("TRIGger:FORCe").is_some() && !c.query {
        state.finish();
        return true;
    }
    if c.matches("WAVeform:POINts").is_some() && c.query {
        out.reply(&format!("+{}", state.record_points()));
        return true;
    }
    if (c.matches("STOP").is_some() || c.matches("RUN").is_some()) && !c.query {
        state.running = c.matches("RUN").is_some();
        return true;
    }
    if c.matches("WAVeform:POINts").is_some() {
        // The record is the memory's; a requested count is taken and not modelled.
        return true;
    }
    if let Some(handled) = panel::handle(
        PANEL,
        &mut state.panel,
        out,
        c,
        &|out, _, v| out.reply(v),
        &signed,
    ) {
        return handled;
    }
    if c.matches("SINGle").is_some() || c.matches("DIGitize").is_some() {
        state.arm();
        if c.matches("DIGitize").is_some() {
            state.complete();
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
        if c.query {
            out.reply(&format!("CHAN{}", state.wave_source));
        } else if let Some(n) = channel_arg(&c.args) {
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
