//! The Tektronix dialect of the mock scope (an MSO44, 4 Series MSO), with `HEADer` on or off as
//! the client chooses.

use super::header::Command;
use super::panel::{self, Entry, Kind, choose};
use super::state::{AcquireType, State};
use super::{Output, Scale, number_arg, scale_setting, setting};
use crate::device::scope::VoltsFormula;

/// Settings kept and reported but not modelled in the signal.
const PANEL: &[Entry] = &[
    Entry {
        pattern: "VERBose",
        kind: Kind::Flag {
            default: true,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "SELect:CH#",
        kind: Kind::Flag {
            default: false,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "CH#:COUPling",
        kind: Kind::Choice(&["DC", "AC", "DCREJect"]),
    },
    Entry {
        pattern: "CH#:TERmination",
        kind: Kind::Number {
            default: 1e6,
            min: 50.0,
            max: 1e6,
        },
    },
    Entry {
        pattern: "CH#:BANdwidth",
        kind: Kind::Number {
            default: 200e6,
            min: 20e6,
            max: 200e6,
        },
    },
    Entry {
        pattern: "HORizontal:DELay:MODe",
        kind: Kind::Flag {
            default: true,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "TRIGger:A:TYPe",
        kind: Kind::Choice(&[
            "EDGe", "WIDth", "TIMEOut", "RUNt", "WINdow", "LOGIc", "SETHold",
        ]),
    },
    Entry {
        pattern: "TRIGger:A:EDGE:SLOpe",
        kind: Kind::Choice(&["RISe", "FALL", "EITher"]),
    },
    Entry {
        pattern: "TRIGger:A:EDGE:COUPling",
        kind: Kind::Choice(&["DC", "HFRej", "LFRej", "NOISErej"]),
    },
    Entry {
        pattern: "TRIGger:A:MODe",
        kind: Kind::Choice(&["AUTO", "NORMal"]),
    },
    Entry {
        pattern: "ACQuire:STOPAfter",
        kind: Kind::Choice(&["RUNSTop", "SEQuence"]),
    },
    // `ACQ:STOPA SEQ;REPE 1` is what ngscopeclient's Tektronix driver sends at connect on its
    // generic path (the one an MSO4 takes). `ACQuire:REPEt` was not found in the 4/5/6 Series
    // programmer manual's ACQuire group as far as it was searched, nor what a real MSO44 answers
    // to it; the mock keeps it as a flag rather than answering -113, by choice.
    Entry {
        pattern: "ACQuire:REPEt",
        kind: Kind::Flag {
            default: false,
            on: "1",
            off: "0",
        },
    },
    Entry {
        pattern: "DATa:ENCdg",
        kind: Kind::Choice(&["RIBinary", "RPBinary", "SRIbinary", "SRPbinary", "ASCIi"]),
    },
    Entry {
        pattern: "DATa:WIDth",
        kind: Kind::Number {
            default: 1.0,
            min: 1.0,
            max: 2.0,
        },
    },
];

fn on(args: &str) -> bool {
    matches!(args.trim().to_ascii_uppercase().as_str(), "1" | "ON")
}

pub(super) fn handle(state: &mut State, out: &mut Output, c: &Command) -> bool {
    let value = number_arg(&c.args);
    let headers = state.long_headers;
    let answer = |out: &mut Output, header: &str, text: String| {
        if headers {
            out.reply(&format!(":{header} {text}"));
        } else {
            out.reply(&text);
        }
    };
    if let Some(n) = c.matches("CH#:SCAle") {
        let header = format!("CH{n}:SCALE");
        return scale_setting(c, out, state, Scale::Volts(n), |out, v| {
            answer(out, &header, format!("{v:E}"))
        });
    }
    if let Some(n) = c.matches("CH#:OFFSet") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        let header = format!("CH{n}:OFFSET");
        return setting(c, out, &mut ch.offset_v, |out, v| {
            answer(out, &header, format!("{v:E}"))
        });
    }
    if c.matches("HORizontal:SCAle").is_some() {
        return scale_setting(c, out, state, Scale::Time, |out, v| {
            answer(out, "HORIZONTAL:SCALE", format!("{v:E}"))
        });
    }
    if c.matches("HORizontal:DELay:TIMe").is_some() {
        return setting(c, out, &mut state.delay_s, |out, v| {
            answer(out, "HORIZONTAL:DELAY:TIME", format!("{v:E}"))
        });
    }
    if c.matches("HORizontal:RECOrdlength").is_some() && c.query {
        let n = state.record_points();
        answer(out, "HORIZONTAL:RECORDLENGTH", n.to_string());
        return true;
    }
    // The 4/5/6 Series' manual-mode record length; the mock's record length is the one above
    // whichever way it is asked (ngscopeclient asks this one while resynchronising).
    if c.matches("HORizontal:MODe:RECOrdlength").is_some() && c.query {
        let n = state.record_points();
        answer(out, "HORIZONTAL:MODE:RECORDLENGTH", n.to_string());
        return true;
    }
    if c.matches("TRIGger:STATE").is_some() && c.query {
        // The manual's states are ARMED, AUTO, READY, SAVE and TRIGGER; they are answered in
        // their short forms, which are what ngscopeclient compares with (`SAV`, `ARM`, `REA`).
        // An armed single sequence is READY (waiting for its trigger), a finished one SAVE.
        let trigger_state = match state.poll() {
            super::state::Acquisition::Armed => "REA",
            super::state::Acquisition::Stopped => "SAV",
            super::state::Acquisition::Idle if state.running => "AUTO",
            super::state::Acquisition::Idle => "SAV",
        };
        answer(out, "TRIGGER:STATE", trigger_state.to_string());
        return true;
    }
    if c.matches("TRIGger").is_some() && !c.query {
        // `TRIGger FORCe`: a trigger now, whatever the condition.
        if choose(&c.args, &["FORCe"]).is_some() {
            state.finish();
        } else {
            out.push_error("-224,\"Illegal parameter value; TRIGger\"".into());
        }
        return true;
    }
    if c.matches("ALLEv").is_some() && c.query {
        // Every queued event as `code,"text"` pairs joined by commas, emptying the queue; an
        // empty queue is event 0. The text of event 0 here is the mock's wording: the manual's
        // exact words for it were not checked.
        let events: Vec<String> = out.errors.drain(..).collect();
        let text = if events.is_empty() {
            "0,\"No events to report - queue empty\"".to_string()
        } else {
            events.join(",")
        };
        answer(out, "ALLEV", text);
        return true;
    }
    if c.matches("LICense:APPID").is_some() && c.query {
        // A quoted, comma-separated list of the licensed applications (DVM, AFG, ...): the
        // mock has none, so the empty string.
        answer(out, "LICENSE:APPID", "\"\"".to_string());
        return true;
    }
    if c.matches("HEADer").is_some() && !c.query {
        state.long_headers = on(&c.args);
        return true;
    }
    if let Some(n) = c.matches("TRIGger:A:LEVel:CH#") {
        if state.channel(n).is_none() {
            return false;
        }
        let header = format!("TRIGGER:A:LEVEL:CH{n}");
        return setting(c, out, &mut state.trigger_level_v, |out, v| {
            answer(out, &header, format!("{v:E}"))
        });
    }
    if c.matches("TRIGger:A:EDGE:SOUrce").is_some() {
        if c.query {
            answer(
                out,
                "TRIGGER:A:EDGE:SOURCE",
                format!("CH{}", state.trigger_source),
            );
        } else if let Some(n) = c
            .args
            .to_ascii_uppercase()
            .strip_prefix("CH")
            .and_then(|d| d.parse::<u8>().ok())
            .filter(|n| (1..=4).contains(n))
        {
            state.trigger_source = n;
        }
        return true;
    }
    if c.matches("ACQuire:MODe").is_some() {
        if c.query {
            let mode = match state.acquire_type {
                AcquireType::Normal => "SAMPLE",
                AcquireType::Average => "AVERAGE",
                AcquireType::Peak => "PEAKDETECT",
                AcquireType::HighResolution => "HIRES",
            };
            answer(out, "ACQUIRE:MODE", mode.to_string());
        } else {
            match choose(&c.args, &["SAMple", "AVErage", "PEAKdetect", "HIRes"]) {
                Some("SAMple") => state.set_acquire_type(AcquireType::Normal),
                Some("AVErage") => state.set_acquire_type(AcquireType::Average),
                Some("PEAKdetect") => state.set_acquire_type(AcquireType::Peak),
                Some(_) => state.set_acquire_type(AcquireType::HighResolution),
                None => out.push_error("-224,\"Illegal parameter value; ACQuire:MODe\"".into()),
            }
        }
        return true;
    }
    if c.matches("ACQuire:NUMAVg").is_some() {
        if c.query {
            answer(out, "ACQUIRE:NUMAVG", state.average_count.to_string());
        } else {
            match value.filter(|v| (2.0..=10240.0).contains(v)) {
                Some(v) => {
                    state.set_average_count(v as u32);
                }
                None => out.push_error("-222,\"Data out of range; ACQuire:NUMAVg\"".into()),
            }
        }
        return true;
    }
    let reply = |out: &mut Output, c: &Command, v: &str| {
        if headers {
            out.reply(&format!(":{} {v}", c.header));
        } else {
            out.reply(v);
        }
    };
    if let Some(handled) = panel::handle(PANEL, &mut state.panel, out, c, &reply, &|v| {
        format!("{v:E}")
    }) {
        return handled;
    }
    if c.matches("ACQuire:STATE").is_some() {
        if c.query {
            // 1 while a single sequence waits for its trigger (a wired rig's edge).
            let running = u8::from(state.poll() == super::state::Acquisition::Armed);
            answer(out, "ACQUIRE:STATE", running.to_string());
        } else if on(&c.args) || c.args.eq_ignore_ascii_case("RUN") {
            state.arm();
        } else if matches!(
            c.args.trim().to_ascii_uppercase().as_str(),
            "0" | "OFF" | "STOP"
        ) {
            // Stopped: an armed sequence ends with what the memory holds.
            state.finish();
            state.running = false;
        }
        return true;
    }
    if c.matches("DATa:SOUrce").is_some() {
        if c.query {
            answer(out, "DATA:SOURCE", format!("CH{}", state.wave_source));
        } else if let Some(n) = c
            .args
            // A list (`CH1, CH2, CH3, CH4`, as ngscopeclient sends at connect) reads out its
            // first source here: whether an MSO44's CURVe? sends several at once was not found.
            .split(',')
            .next()
            .unwrap_or("")
            .trim()
            .to_ascii_uppercase()
            .strip_prefix("CH")
            .and_then(|d| d.parse::<u8>().ok())
            .filter(|n| (1..=4).contains(n))
        {
            state.wave_source = n;
        }
        return true;
    }
    if c.matches("DATa:STARt").is_some() {
        if c.query {
            answer(out, "DATA:START", (state.wave_start + 1).to_string());
        } else if let Some(v) = value.filter(|v| *v >= 1.0) {
            state.wave_start = v as usize - 1;
        }
        return true;
    }
    if c.matches("DATa:STOP").is_some() {
        if c.query {
            answer(
                out,
                "DATA:STOP",
                state.wave_stop.min(state.record_points()).to_string(),
            );
        } else if let Some(v) = value.filter(|v| *v >= 1.0) {
            state.wave_stop = v.min(usize::MAX as f64) as usize;
        }
        return true;
    }
    if c.matches("WFMOutpre").is_some() && c.query {
        let s = &*state;
        let VoltsFormula::Tektronix {
            y_mult,
            y_off,
            y_zero,
        } = s.formula(s.wave_source)
        else {
            return false;
        };
        let stop = s.wave_stop.min(s.record_points());
        let points = stop.saturating_sub(s.wave_start).max(1);
        let dt = s.dt_s();
        // XZERO is the time of the first point sent (DATa:STARt), as on the scope.
        let x_zero = s.t0_s() + s.wave_start as f64 * dt;
        let wfid = format!(
            "\"Ch{}, DC coupling, {:E}V/div, {:E}s/div, {} points, Sample mode\"",
            s.wave_source,
            s.channels[0].volts_per_div,
            s.seconds_per_div,
            s.record_points()
        );
        let values = [
            ("BYT_NR", "1".to_string()),
            ("BIT_NR", "8".to_string()),
            ("ENCDG", "BINARY".to_string()),
            ("BN_FMT", "RI".to_string()),
            ("BYT_OR", "MSB".to_string()),
            ("WFID", wfid),
            ("NR_PT", points.to_string()),
            ("PT_FMT", "Y".to_string()),
            ("XUNIT", "\"s\"".to_string()),
            ("XINCR", format!("{dt:E}")),
            ("XZERO", format!("{x_zero:E}")),
            ("PT_OFF", "0".to_string()),
            ("YUNIT", "\"V\"".to_string()),
            ("YMULT", format!("{y_mult:E}")),
            ("YOFF", format!("{y_off:E}")),
            ("YZERO", format!("{y_zero:E}")),
        ];
        let body: Vec<String> = values
            .iter()
            .map(|(k, v)| {
                if headers {
                    format!("{k} {v}")
                } else {
                    v.clone()
                }
            })
            .collect();
        let text = body.join(";");
        if headers {
            out.reply(&format!(":WFMOUTPRE:{text}"));
        } else {
            out.reply(&text);
        }
        return true;
    }
    if c.matches("CURVe").is_some() && c.query {
        let s = &mut *state;
        let stop = s.wave_stop.min(s.record_points());
        let codes = s.codes(
            s.wave_source,
            s.wave_start,
            stop.saturating_sub(s.wave_start),
        );
        let prefix = if headers { ":CURVE " } else { "" };
        out.reply_block(prefix, codes, b"\n");
        return true;
    }
    false
}
