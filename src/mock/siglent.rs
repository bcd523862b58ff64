//! The Siglent SDS X-E dialect of the mock scope; replies carry short headers, as the X-E's do
//! at power-on, or none after `CHDR OFF` (header and unit both left out, as the guide says).
//! Commands take the guide's long names as well as the short ones (`C1:VOLT_DIV?` is
//! `C1:VDIV?`), as ngscopeclient's siglent driver sends them.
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

/// The X-E's memory depths (one channel), power-on first.
const MEMORY_SIZES: &[&str] = &["14M", "7M", "1.4M", "700K", "140K", "70K", "14K", "7K"];

/// Settings kept and reported but not modelled in the signal; the X-E answers with the
/// header it was asked (`C1:TRSL POS`).
const PANEL: &[Entry] = &[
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
    // Siglent mnemonics have no short forms: `WINDOW` is answered in full.
    Entry {
        pattern: "C#:TRSL",
        kind: Kind::Choice(&["POS", "NEG", "WINDOW"]),
    },
    Entry {
        pattern: "C#:INVS",
        kind: Kind::Flag {
            default: false,
            on: "ON",
            off: "OFF",
        },
    },
    Entry {
        pattern: "C#:TRCP",
        kind: Kind::Choice(&["DC", "AC", "HFREJ", "LFREJ"]),
    },
    Entry {
        pattern: "MSIZ",
        kind: Kind::Choice(MEMORY_SIZES),
    },
];

/// The guide's long names and the short ones they stand for; a header is matched by its short
/// form (`C1:VOLT_DIV?` is `C1:VDIV?`), and answered with it.
const LONG_NAMES: &[(&str, &str)] = &[
    ("COMM_HEADER", "CHDR"),
    ("VOLT_DIV", "VDIV"),
    ("OFFSET", "OFST"),
    ("TRACE", "TRA"),
    ("COUPLING", "CPL"),
    ("ATTENUATION", "ATTN"),
    ("BANDWIDTH_LIMIT", "BWL"),
    ("INVERTSET", "INVS"),
    ("SAMPLE_STATUS", "SAST"),
    ("SAMPLE_RATE", "SARA"),
    ("SAMPLE_NUM", "SANU"),
    ("MEMORY_SIZE", "MSIZ"),
    ("TIME_DIV", "TDIV"),
    ("TRIG_MODE", "TRMD"),
    ("TRIG_DELAY", "TRDL"),
    ("TRIG_SELECT", "TRSE"),
    ("TRIG_LEVEL", "TRLV"),
    ("TRIG_SLOPE", "TRSL"),
    ("TRIG_COUPLING", "TRCP"),
    ("WAVEFORM_SETUP", "WFSU"),
    ("WAVEFORM", "WF"),
    ("ACQUIRE_WAY", "ACQW"),
    ("ARM_ACQUISITION", "ARM"),
];

/// `c` with each long name in its header replaced by its short one.
fn short_names(c: &Command) -> Command {
    let nodes: Vec<&str> = c
        .header
        .split(':')
        .map(|node| {
            LONG_NAMES
                .iter()
                .find(|(long, _)| *long == node)
                .map_or(node, |(_, short)| short)
        })
        .collect();
    Command {
        header: nodes.join(":"),
        query: c.query,
        args: c.args.clone(),
    }
}

/// Where `CHDR` (`COMM_HEADER`) keeps its choice.
const HEADER_MODE: &str = "CHDR";

/// Whether replies carry their header and unit: `CHDR SHORT` (power-on) or `CHDR OFF`.
/// `CHDR LONG` is taken but answered as SHORT: the long-header replies are not modelled.
fn headers_on(state: &State) -> bool {
    state
        .panel
        .get(HEADER_MODE)
        .is_none_or(|mode| mode != "OFF")
}

/// A reply as the header mode has it: `HEADER value[unit]`, or the value alone.
fn say(out: &mut Output, headers: bool, header: &str, value: &str, unit: &str) {
    if headers {
        out.reply(&format!("{header} {value}{unit}"));
    } else {
        out.reply(value);
    }
}

/// `BWL C1,ON,C2,OFF` (the guide's global form; ngscopeclient sends `BANDWIDTH_LIMIT C1,ON`):
/// each channel's flag, kept where the panel keeps `Cn:BWL`'s.
fn bandwidth_limits(state: &mut State, out: &mut Output, args: &str) {
    let parts: Vec<String> = args
        .split(',')
        .map(|p| p.trim().to_ascii_uppercase())
        .collect();
    for pair in parts.chunks(2) {
        let channel = pair[0]
            .strip_prefix('C')
            .and_then(|d| d.parse::<u8>().ok())
            .filter(|n| (1..=4).contains(n));
        match (channel, pair.get(1).map(String::as_str)) {
            (Some(n), Some(mode @ ("ON" | "OFF"))) => {
                state.panel.insert(format!("C#:BWL#{n}"), mode.to_string());
            }
            _ => {
                out.push_error("-224,\"Illegal parameter value; BWL\"".into());
                return;
            }
        }
    }
}

pub(super) fn handle(state: &mut State, out: &mut Output, c: &Command) -> bool {
    let c = &short_names(c);
    let headers = headers_on(state);
    if c.matches("CHDR").is_some() {
        if c.query {
            let mode = state.panel.get(HEADER_MODE).cloned();
            say(out, headers, "CHDR", mode.as_deref().unwrap_or("SHORT"), "");
        } else {
            match c.args.trim().to_ascii_uppercase().as_str() {
                mode @ ("OFF" | "SHORT" | "LONG") => {
                    state.panel.insert(HEADER_MODE.into(), mode.into());
                }
                _ => out.push_error("-224,\"Illegal parameter value; CHDR\"".into()),
            }
        }
        return true;
    }
    if c.matches("BWL").is_some() && !c.query {
        bandwidth_limits(state, out, &c.args);
        return true;
    }
    // Whether the channel is shown (and so acquired): channel 1 alone at power-on.
    if let Some(n) = c.matches("C#:TRA") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        if c.query {
            say(
                out,
                headers,
                &format!("C{n}:TRA"),
                if ch.displayed { "ON" } else { "OFF" },
                "",
            );
        } else if let Some(on) = panel::flag_arg(&c.args) {
            ch.displayed = on;
        } else {
            out.push_error("-224,\"Illegal parameter value; TRA\"".into());
        }
        return true;
    }
    if let Some(n) = c.matches("C#:VDIV") {
        return scale_setting(c, out, state, Scale::Volts(n), |out, v| {
            say(out, headers, &format!("C{n}:VDIV"), &format!("{v:E}"), "V")
        });
    }
    if let Some(n) = c.matches("C#:OFST") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        return setting(c, out, &mut ch.offset_v, |out, v| {
            say(out, headers, &format!("C{n}:OFST"), &format!("{v:E}"), "V")
        });
    }
    if c.matches("TDIV").is_some() {
        return scale_setting(c, out, state, Scale::Time, |out, v| {
            say(out, headers, "TDIV", &format!("{v:E}"), "S")
        });
    }
    if c.matches("TRDL").is_some() {
        return setting(c, out, &mut state.delay_s, |out, v| {
            say(out, headers, "TRDL", &format!("{v:E}"), "S")
        });
    }
    if c.matches("SARA").is_some() && c.query {
        let rate = 1.0 / state.dt_s();
        say(out, headers, "SARA", &format!("{rate:E}"), "Sa/s");
        return true;
    }
    if c.matches("SANU").is_some() && c.query {
        let points = state.record_points();
        say(out, headers, "SANU", &points.to_string(), "pts");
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
            say(out, headers, "ACQW", &mode, "");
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
            let level = format!("{:E}", state.trigger_level_v);
            say(out, headers, &format!("C{n}:TRLV"), &level, "V");
        } else if let Some(v) = number_arg(&c.args) {
            state.trigger_level_v = v;
        }
        return true;
    }
    if c.matches("MSIZ").is_some()
        && !c.query
        && panel::choose(&c.args, MEMORY_SIZES).is_some()
        && let Some(points) = memory_size(&c.args)
    {
        // The depth the panel shows is the record's too (within the instrument's).
        state.memory_depth = points.clamp(1, state.hardware.max_record_points);
    }
    let answer =
        |out: &mut Output, c: &Command, value: &str| say(out, headers, &c.header, value, "");
    if let Some(handled) = panel::handle(PANEL, &mut state.panel, out, c, &answer, &|v| {
        format!("{v:E}")
    }) {
        return handled;
    }
    if c.matches("TRSE").is_some() {
        return trigger_select(state, out, c, headers);
    }
    if c.matches("TRMD").is_some() {
        return trigger_mode(state, out, c, headers);
    }
    if c.matches("ARM").is_some() && !c.query {
        state.arm();
        return true;
    }
    if c.matches("STOP").is_some() && !c.query {
        state.running = false;
        state.finish();
        state.panel.insert(TRIGGER_MODE.into(), "STOP".into());
        return true;
    }
    if c.matches("SAST").is_some() && c.query {
        let status = match state.poll() {
            Acquisition::Armed => "Trig'd",
            Acquisition::Stopped => "Stop",
            Acquisition::Idle => "Auto",
        };
        say(out, headers, "SAST", status, "");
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
            return descriptor(state, out, n, headers);
        }
        if !c.args.eq_ignore_ascii_case("DAT2") {
            return false;
        }
        let s = &mut *state;
        let stop = s.wave_stop.min(s.record_points());
        let codes = s.codes(n, s.wave_start, stop.saturating_sub(s.wave_start));
        // Without headers the `Cn:WF ` goes and `DAT2,` stays; the X-E's exact form with
        // headers off we did not find (ngscopeclient reads past whatever precedes the `#`).
        let prefix = if headers {
            format!("C{n}:WF DAT2,")
        } else {
            "DAT2,".to_string()
        };
        out.reply_block(&prefix, codes, b"\n\n");
        return true;
    }
    false
}

/// `Cn:WF? DESC`: the descriptor of the current `WFSU` window of channel `n`'s record, framed
/// as `DAT2` is (`Cn:WF DESC,#9000000346`, the block, two newlines).
fn descriptor(state: &mut State, out: &mut Output, n: u8, headers: bool) -> bool {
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
    let prefix = if headers {
        format!("C{n}:WF DESC,")
    } else {
        "DESC,".to_string()
    };
    out.reply_block(&prefix, SharedCodes { data: bytes, range }, b"\n\n");
    true
}

/// Where `TRMD` keeps its mode.
const TRIGGER_MODE: &str = "TRMD";

/// `TRMD AUTO|NORM|SINGLE|STOP` and its query (`AUTO` at power-on): `SINGLE` arms a shot,
/// `STOP` stops the acquisition, `AUTO` and `NORM` run.
fn trigger_mode(state: &mut State, out: &mut Output, c: &Command, headers: bool) -> bool {
    if c.query {
        let mode = state.panel.get(TRIGGER_MODE).cloned();
        say(out, headers, "TRMD", mode.as_deref().unwrap_or("AUTO"), "");
        return true;
    }
    let mode = c.args.trim().to_ascii_uppercase();
    match mode.as_str() {
        "SINGLE" => state.arm(),
        "STOP" => {
            state.running = false;
            state.finish();
        }
        "AUTO" | "NORM" => state.running = true,
        _ => {
            out.push_error("-224,\"Illegal parameter value; TRMD\"".into());
            return true;
        }
    }
    state.panel.insert(TRIGGER_MODE.into(), mode);
    true
}

/// `TRSE EDGE,SR,C1,HT,OFF` (type, source, hold-off type) and its query, in that form: the
/// mock's trigger is an edge trigger on a channel, without hold-off.
fn trigger_select(state: &mut State, out: &mut Output, c: &Command, headers: bool) -> bool {
    if c.query {
        let value = format!("EDGE,SR,C{},HT,OFF", state.trigger_source);
        say(out, headers, "TRSE", &value, "");
        return true;
    }
    let parts: Vec<String> = c
        .args
        .split(',')
        .map(|p| p.trim().to_ascii_uppercase())
        .collect();
    let source = match parts.as_slice() {
        [kind, sr, source, ..] if kind == "EDGE" && sr == "SR" => source
            .strip_prefix('C')
            .and_then(|d| d.parse::<u8>().ok())
            .filter(|n| (1..=4).contains(n)),
        _ => None,
    };
    match source {
        Some(n) => state.trigger_source = n,
        None => out.push_error("-224,\"Illegal parameter value; TRSE\"".into()),
    }
    true
}

/// A `MSIZ` choice in points (`14K` is 14 000, `1.4M` 1 400 000).
fn memory_size(args: &str) -> Option<usize> {
    let arg = args.trim().to_ascii_uppercase();
    let (number, scale) = match arg.strip_suffix('M') {
        Some(n) => (n, 1e6),
        None => (arg.strip_suffix('K')?, 1e3),
    };
    let points = number.parse::<f64>().ok()? * scale;
    (points.is_finite() && points >= 1.0).then(|| points.round() as usize)
}
