//! The Rigol DS1000Z dialect of the mock scope: the channel, time base, trigger, acquisition and
//! waveform commands of the DS1000Z programming guide, set and queried, with the replies in the
//! scope's own forms (`1.000000e-03`, `CHAN1`, `POS`, `1`), so that third-party clients
//! (libsigrok's rigol-ds driver, PyVISA scripts) can drive it as they drive the scope.
//!
//! Settings are applied as the scope applies them: scales to its 1-2-5 steps within its range
//! (a value outside it clamped, with -222 in the error queue), averages to powers of two. The
//! waveform readout has the guide's three modes: `NORMal` (the power-on mode) reads the screen,
//! 1200 points across 12 divisions whatever the time base; `RAW` reads the memory; `MAXimum`
//! reads the screen while running and the memory when stopped. `BYTE`, `WORD` (two bytes per
//! point, the code in the low byte) and `ASCii` (volts as text) formats, in the guide's chunk
//! limits (250 000, 125 000 and 15 625 points per `:WAV:DATA?`).

use super::header::Command;
use super::output::SharedCodes;
use super::panel::{self, Entry, Kind, choose, flag_arg};
use super::state::{AcquireType, Acquisition, State, WaveFormat};
use super::{Output, channel_arg, number_arg};
use crate::device::scope::VoltsFormula;
use crate::device::scope::rigol::BYTE_CHUNK_POINTS;
use std::sync::Arc;

/// Settings kept and reported but not modelled in the signal.
const PANEL: &[Entry] = &[
    Entry {
        pattern: "CHANnel#:COUPling",
        kind: Kind::Choice(&["DC", "AC", "GND"]),
    },
    Entry {
        pattern: "CHANnel#:BWLimit",
        kind: Kind::Choice(&["OFF", "20M"]),
    },
    Entry {
        pattern: "CHANnel#:INVert",
        kind: Kind::Flag {
            default: false,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "CHANnel#:VERNier",
        kind: Kind::Flag {
            default: false,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "CHANnel#:UNITs",
        kind: Kind::Choice(&["VOLTage", "WATT", "AMPere", "UNKNown"]),
    },
    Entry {
        pattern: "CHANnel#:TCAL",
        kind: Kind::Number {
            default: 0.0,
            min: -100e-9,
            max: 100e-9,
        },
    },
    // ngscopeclient's rigol driver sends `:TIM:VERN ON` to every DS1000Z at connect and never
    // reads it back. The DS1000Z guide's :TIMebase list (DELay:ENABle, DELay:OFFSet,
    // DELay:SCALe, [MAIN]:OFFSet, [MAIN]:SCALe, MODE) has no VERNier (the MSO5000's has); what
    // the DS1000Z firmware does with it we could not find. The mock keeps it as the 0/1 flag
    // `:CHANnel<n>:VERNier` is, so that client's connect leaves the error queue empty.
    Entry {
        pattern: "TIMebase:VERNier",
        kind: Kind::Flag {
            default: false,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "TIMebase:MODE",
        kind: Kind::Choice(&["MAIN", "XY", "ROLL"]),
    },
    Entry {
        pattern: "TIMebase:DELay:ENABle",
        kind: Kind::Flag {
            default: false,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "TRIGger:MODE",
        kind: Kind::Choice(&[
            "EDGE", "PULSe", "RUNT", "WIND", "SLOPe", "NEDGe", "PATTern", "DELay", "TIMeout",
            "DURation", "SHOLd", "RS232", "IIC", "SPI",
        ]),
    },
    Entry {
        pattern: "TRIGger:COUPling",
        kind: Kind::Choice(&["DC", "AC", "LFReject", "HFReject"]),
    },
    Entry {
        pattern: "TRIGger:SWEep",
        kind: Kind::Choice(&["AUTO", "NORMal", "SINGle"]),
    },
    Entry {
        pattern: "TRIGger:HOLDoff",
        kind: Kind::Number {
            default: 16e-9,
            min: 16e-9,
            max: 10.0,
        },
    },
    Entry {
        pattern: "TRIGger:NREJect",
        kind: Kind::Flag {
            default: false,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "TRIGger:POSition",
        kind: Kind::Fixed("-2"),
    },
    // The guide's :MATH:DISPlay <bool>: the query returns 1 or 0, off at power-on.
    Entry {
        pattern: "MATH:DISPlay",
        kind: Kind::Flag {
            default: false,
            on: "1",
            off: "0",
        },
    },
    // The :LA commands are the MSO1000Z's; this mock is a DS1054Z, which has no logic
    // analyzer. What a DS model answers to `:LA:STAT?` we could not find, so it answers what
    // clients that ask (libsigrok's rigol-ds, scopehal's LA-aware fork) read as "off": `0`.
    Entry {
        pattern: "LA:STATe",
        kind: Kind::Fixed("0"),
    },
    // `*OPT?` is not in the DS1000Z guide's IEEE 488.2 list, and a scopehal fork notes the
    // DS1000Z has no way to query installed options; a real one may not answer at all. The
    // mock answers IEEE 488.2's reply for "no options to report", `0`, which no client reads
    // as an option present.
    Entry {
        pattern: "*OPT",
        kind: Kind::Fixed("0"),
    },
];

/// The memory depths `:ACQuire:MDEPth` takes with one channel on (the guide's list; two
/// channels halve them, four quarter them, which the mock, with one channel on, does not need).
const DEPTHS: [usize; 5] = [12_000, 120_000, 1_200_000, 12_000_000, 24_000_000];

/// The panel key marking the memory depth as set to AUTO.
const AUTO_DEPTH: &str = "ACQuire:MDEPth AUTO";

/// A number as the DS1000Z writes it: `1.000000e-03`.
pub(crate) fn rigol_number(v: f64) -> String {
    let text = format!("{v:.6e}");
    match text.split_once('e') {
        Some((mantissa, exponent)) => {
            let e: i32 = exponent.parse().unwrap_or(0);
            let sign = if e < 0 { '-' } else { '+' };
            format!("{mantissa}e{sign}{:02}", e.abs())
        }
        None => text,
    }
}

/// The readout follows the waveform mode and the run state.
fn update_readout(state: &mut State) {
    let mode = state
        .panel
        .get("WAVeform:MODE")
        .map(String::as_str)
        .unwrap_or("NORM");
    state.screen_readout = match mode {
        "RAW" => false,
        "MAX" => state.running,
        _ => true,
    };
}

fn push(out: &mut Output, error: Option<String>) {
    if let Some(e) = error {
        out.push_error(e);
    }
}

pub(super) fn handle(state: &mut State, out: &mut Output, c: &Command) -> bool {
    if let Some(handled) = channel(state, out, c) {
        return handled;
    }
    if let Some(handled) = timebase_and_trigger(state, out, c) {
        return handled;
    }
    if let Some(handled) = acquisition(state, out, c) {
        return handled;
    }
    if let Some(handled) = waveform(state, out, c) {
        return handled;
    }
    let answer = |out: &mut Output, _: &Command, v: &str| out.reply(v);
    panel::handle(PANEL, &mut state.panel, out, c, &answer, &rigol_number).unwrap_or(false)
}

fn channel(state: &mut State, out: &mut Output, c: &Command) -> Option<bool> {
    let value = number_arg(&c.args);
    if let Some(n) = c.matches("CHANnel#:SCALe") {
        let ch = state.channel(n)?;
        if c.query {
            out.reply(&rigol_number(ch.volts_per_div));
        } else if let Some(v) = value.filter(|v| *v > 0.0) {
            push(out, state.set_volts_per_div(n, v));
        } else {
            out.push_error("-224,\"Illegal parameter value; CHANnel:SCALe\"".into());
        }
        return Some(true);
    }
    if let Some(n) = c.matches("CHANnel#:RANGe") {
        let ch = state.channel(n)?;
        if c.query {
            out.reply(&rigol_number(ch.volts_per_div * 8.0));
        } else if let Some(v) = value.filter(|v| *v > 0.0) {
            push(out, state.set_volts_per_div(n, v / 8.0));
        }
        return Some(true);
    }
    if let Some(n) = c.matches("CHANnel#:OFFSet") {
        let ch = state.channel(n)?;
        if c.query {
            out.reply(&rigol_number(ch.offset_v));
        } else if let Some(v) = value {
            ch.offset_v = v;
        }
        return Some(true);
    }
    if let Some(n) = c.matches("CHANnel#:DISPlay") {
        let ch = state.channel(n)?;
        if c.query {
            out.reply(if ch.displayed { "1" } else { "0" });
        } else if let Some(on) = flag_arg(&c.args) {
            ch.displayed = on;
        } else {
            out.push_error("-224,\"Illegal parameter value; CHANnel:DISPlay\"".into());
        }
        return Some(true);
    }
    if let Some(n) = c.matches("CHANnel#:PROBe") {
        let probe = state.channel(n)?.probe;
        if c.query {
            out.reply(&rigol_number(probe));
        } else if !value.is_some_and(|v| state.set_probe(n, v)) {
            out.push_error("-224,\"Illegal parameter value; CHANnel:PROBe\"".into());
        }
        return Some(true);
    }
    None
}

fn timebase_and_trigger(state: &mut State, out: &mut Output, c: &Command) -> Option<bool> {
    let value = number_arg(&c.args);
    // `[:MAIN]` is optional in the guide: `:TIM:SCAL` and `:TIM:MAIN:SCAL` are one setting.
    if c.matches("TIMebase:MAIN:SCALe").is_some() || c.matches("TIMebase:SCALe").is_some() {
        if c.query {
            out.reply(&rigol_number(state.seconds_per_div));
        } else if let Some(v) = value.filter(|v| *v > 0.0) {
            push(out, state.set_seconds_per_div(v));
        } else {
            out.push_error("-224,\"Illegal parameter value; TIMebase:SCALe\"".into());
        }
        return Some(true);
    }
    if c.matches("TIMebase:MAIN:OFFSet").is_some() || c.matches("TIMebase:OFFSet").is_some() {
        if c.query {
            out.reply(&rigol_number(state.delay_s));
        } else if let Some(v) = value {
            state.delay_s = v;
        }
        return Some(true);
    }
    if c.matches("TRIGger:EDGe:SOURce").is_some() {
        if c.query {
            out.reply(&format!("CHAN{}", state.trigger_source));
        } else if let Some(n) = channel_arg(&c.args) {
            state.trigger_source = n;
        } else if choose(&c.args, &["AC"]).is_none() {
            out.push_error("-224,\"Illegal parameter value; TRIGger:EDGe:SOURce\"".into());
        }
        return Some(true);
    }
    if c.matches("TRIGger:EDGe:SLOPe").is_some() {
        if c.query {
            let slope = state
                .panel
                .get("TRIGger:EDGe:SLOPe")
                .cloned()
                .unwrap_or_else(|| "POS".into());
            out.reply(&slope);
        } else if let Some(s) = choose(&c.args, &["POSitive", "NEGative", "RFALl"]) {
            state.trigger_rising = s != "NEGative";
            let short: String = s.chars().filter(|c| !c.is_ascii_lowercase()).collect();
            state.panel.insert("TRIGger:EDGe:SLOPe".into(), short);
        } else {
            out.push_error("-224,\"Illegal parameter value; TRIGger:EDGe:SLOPe\"".into());
        }
        return Some(true);
    }
    if c.matches("TRIGger:EDGe:LEVel").is_some() {
        if c.query {
            out.reply(&rigol_number(state.trigger_level_v));
        } else if let Some(v) = value {
            state.trigger_level_v = v;
        }
        return Some(true);
    }
    if c.matches("TRIGger:STATus").is_some() && c.query {
        let status = match state.poll() {
            Acquisition::Armed => "WAIT",
            Acquisition::Stopped => "STOP",
            Acquisition::Idle if state.running => "AUTO",
            Acquisition::Idle => "STOP",
        };
        out.reply(status);
        return Some(true);
    }
    None
}

fn acquisition(state: &mut State, out: &mut Output, c: &Command) -> Option<bool> {
    let value = number_arg(&c.args);
    if c.matches("ACQuire:TYPE").is_some() {
        if c.query {
            out.reply(match state.acquire_type {
                AcquireType::Normal => "NORM",
                AcquireType::Average => "AVER",
                AcquireType::Peak => "PEAK",
                AcquireType::HighResolution => "HRES",
            });
        } else {
            let kind = match choose(&c.args, &["NORMal", "AVERages", "PEAK", "HRESolution"]) {
                Some("NORMal") => Some(AcquireType::Normal),
                Some("AVERages") => Some(AcquireType::Average),
                Some("PEAK") => Some(AcquireType::Peak),
                Some("HRESolution") => Some(AcquireType::HighResolution),
                _ => None,
            };
            match kind {
                Some(kind) => state.set_acquire_type(kind),
                None => out.push_error("-224,\"Illegal parameter value; ACQuire:TYPE\"".into()),
            }
        }
        return Some(true);
    }
    if c.matches("ACQuire:AVERages").is_some() {
        if c.query {
            out.reply(&state.average_count.to_string());
        } else {
            // The guide: 2^n from 2 to 1024; anything else is refused, the count kept.
            match value.filter(|v| (2.0..=1024.0).contains(v) && (*v as u32).is_power_of_two()) {
                Some(v) => {
                    state.set_average_count(v as u32);
                }
                None => out.push_error("-224,\"Illegal parameter value; ACQuire:AVERages\"".into()),
            }
        }
        return Some(true);
    }
    if c.matches("ACQuire:MDEPth").is_some() {
        // Set to AUTO, a DS1054Z answers `AUTO`, not the depth it chose (ngscopeclient's
        // issue #973 shows one doing so), until a number is set.
        if c.query && state.panel.contains_key(AUTO_DEPTH) {
            out.reply("AUTO");
        } else if c.query {
            out.reply(&state.memory_depth.to_string());
        } else if c.args.trim().eq_ignore_ascii_case("AUTO") {
            state.memory_depth = state.hardware.max_record_points;
            state.panel.insert(AUTO_DEPTH.into(), "AUTO".into());
        } else if let Some(d) = value
            .map(|v| v as usize)
            .filter(|d| DEPTHS.contains(d) && *d <= state.hardware.max_record_points)
        {
            state.memory_depth = d;
            state.panel.remove(AUTO_DEPTH);
        } else {
            out.push_error("-224,\"Illegal parameter value; ACQuire:MDEPth\"".into());
        }
        return Some(true);
    }
    if c.matches("ACQuire:SRATe").is_some() && c.query {
        let memory = state
            .hardware
            .record_points(state.seconds_per_div, state.memory_depth);
        let rate = memory as f64 / (state.seconds_per_div * state.hardware.divisions);
        out.reply(&rigol_number(rate));
        return Some(true);
    }
    if c.matches("SINGle").is_some() && !c.query {
        state.running = false;
        state.arm();
        update_readout(state);
        return Some(true);
    }
    if c.matches("RUN").is_some() && !c.query {
        state.running = true;
        update_readout(state);
        return Some(true);
    }
    if c.matches("STOP").is_some() && !c.query {
        state.running = false;
        state.finish();
        update_readout(state);
        return Some(true);
    }
    if (c.matches("TFORce").is_some() || c.matches("CLEar").is_some()) && !c.query {
        state.finish();
        return Some(true);
    }
    if c.matches("AUToscale").is_some() && !c.query {
        let v = state
            .hardware
            .auto_volts_per_div(state.source.signal.peak_v());
        push(out, state.set_volts_per_div(1, v));
        return Some(true);
    }
    None
}

fn waveform(state: &mut State, out: &mut Output, c: &Command) -> Option<bool> {
    let value = number_arg(&c.args);
    if c.matches("WAVeform:SOURce").is_some() {
        if c.query {
            out.reply(&format!("CHAN{}", state.wave_source));
        } else if let Some(n) = channel_arg(&c.args) {
            state.wave_source = n;
        } else {
            out.push_error("-224,\"Illegal parameter value; WAVeform:SOURce\"".into());
        }
        return Some(true);
    }
    if c.matches("WAVeform:MODE").is_some() {
        if c.query {
            let mode = state.panel.get("WAVeform:MODE").cloned();
            out.reply(mode.as_deref().unwrap_or("NORM"));
        } else if let Some(m) = choose(&c.args, &["NORMal", "MAXimum", "RAW"]) {
            let short: String = m.chars().filter(|c| !c.is_ascii_lowercase()).collect();
            state.panel.insert("WAVeform:MODE".into(), short);
            update_readout(state);
        } else {
            out.push_error("-224,\"Illegal parameter value; WAVeform:MODE\"".into());
        }
        return Some(true);
    }
    if c.matches("WAVeform:FORMat").is_some() {
        if c.query {
            out.reply(match state.wave_format {
                WaveFormat::Byte => "BYTE",
                WaveFormat::Word => "WORD",
                WaveFormat::Ascii => "ASC",
            });
        } else {
            match choose(&c.args, &["WORD", "BYTE", "ASCii"]) {
                Some("WORD") => state.wave_format = WaveFormat::Word,
                Some("BYTE") => state.wave_format = WaveFormat::Byte,
                Some(_) => state.wave_format = WaveFormat::Ascii,
                None => out.push_error("-224,\"Illegal parameter value; WAVeform:FORMat\"".into()),
            }
        }
        return Some(true);
    }
    if c.matches("WAVeform:STARt").is_some() {
        if c.query {
            out.reply(&(state.wave_start + 1).to_string());
        } else if let Some(v) = value.filter(|v| *v >= 1.0) {
            state.wave_start = (v as usize - 1).min(state.record_points().saturating_sub(1));
        }
        return Some(true);
    }
    if c.matches("WAVeform:STOP").is_some() {
        if c.query {
            out.reply(&state.wave_stop.min(state.record_points()).to_string());
        } else if let Some(v) = value.filter(|v| *v >= 1.0) {
            state.wave_stop = v.min(usize::MAX as f64) as usize;
        }
        return Some(true);
    }
    let VoltsFormula::Rigol {
        y_increment,
        y_origin,
        y_reference,
    } = state.formula(state.wave_source)
    else {
        return None;
    };
    let (points, dt, t0) = (state.record_points(), state.dt_s(), state.t0_s());
    let mode_type = if state.screen_readout { 0 } else { 2 };
    let scalar_queries: [(&str, String); 6] = [
        ("WAVeform:XINCrement", rigol_number(dt)),
        ("WAVeform:XORigin", rigol_number(t0)),
        ("WAVeform:XREFerence", "0".to_string()),
        ("WAVeform:YINCrement", rigol_number(y_increment)),
        ("WAVeform:YORigin", format!("{y_origin}")),
        ("WAVeform:YREFerence", format!("{y_reference}")),
    ];
    for (pattern, reply) in &scalar_queries {
        if c.matches(pattern).is_some() && c.query {
            out.reply(reply);
            return Some(true);
        }
    }
    if c.matches("WAVeform:PREamble").is_some() && c.query {
        let format = match state.wave_format {
            WaveFormat::Byte => 0,
            WaveFormat::Word => 1,
            WaveFormat::Ascii => 2,
        };
        out.reply(&format!(
            "{format},{mode_type},{points},1,{},{},0,{},{},{y_reference}",
            rigol_number(dt),
            rigol_number(t0),
            rigol_number(y_increment),
            y_origin
        ));
        return Some(true);
    }
    if c.matches("WAVeform:DATA").is_some() && c.query {
        let s = &mut *state;
        let stop = s.wave_stop.min(s.record_points());
        // The guide's most points per read, whatever the window asks.
        let most = match s.wave_format {
            WaveFormat::Byte => BYTE_CHUNK_POINTS,
            WaveFormat::Word => BYTE_CHUNK_POINTS / 2,
            WaveFormat::Ascii => 15_625,
        };
        let count = stop.saturating_sub(s.wave_start).min(most);
        let codes = s.codes(s.wave_source, s.wave_start, count);
        let payload = match s.wave_format {
            WaveFormat::Byte => codes,
            WaveFormat::Word => owned(codes.as_slice().iter().flat_map(|&b| [b, 0]).collect()),
            WaveFormat::Ascii => {
                let formula = s.formula(s.wave_source);
                let text: Vec<String> = codes
                    .as_slice()
                    .iter()
                    .map(|&b| rigol_number(formula.volts(f64::from(b))))
                    .collect();
                owned(text.join(",").into_bytes())
            }
        };
        out.reply_block_padded(payload, b"\n");
        return Some(true);
    }
    None
}

fn owned(bytes: Vec<u8>) -> SharedCodes {
    let range = 0..bytes.len();
    SharedCodes {
        data: Arc::from(bytes),
        range,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_as_the_scope_writes_them() {
        assert_eq!(rigol_number(1e-3), "1.000000e-03");
        assert_eq!(rigol_number(5e-9), "5.000000e-09");
        assert_eq!(rigol_number(50.0), "5.000000e+01");
        assert_eq!(rigol_number(0.0), "0.000000e+00");
        assert_eq!(rigol_number(-2.5e-8), "-2.500000e-08");
    }
}
