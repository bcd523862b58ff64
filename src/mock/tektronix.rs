//! The Tektronix dialect of the mock scope, with `HEADer` on or off as the client chooses.

use super::header::Command;
use super::state::State;
use super::{Output, Takes, number_arg, setting};
use crate::device::scope::VoltsFormula;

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
        let Some(ch) = state.channel(n) else {
            return false;
        };
        let header = format!("CH{n}:SCALE");
        return setting(c, out, &mut ch.volts_per_div, Takes::Positive, |out, v| {
            answer(out, &header, format!("{v:E}"))
        });
    }
    if let Some(n) = c.matches("CH#:OFFSet") {
        let Some(ch) = state.channel(n) else {
            return false;
        };
        let header = format!("CH{n}:OFFSET");
        return setting(c, out, &mut ch.offset_v, Takes::Any, |out, v| {
            answer(out, &header, format!("{v:E}"))
        });
    }
    if c.matches("HORizontal:SCAle").is_some() {
        return setting(
            c,
            out,
            &mut state.seconds_per_div,
            Takes::Positive,
            |out, v| answer(out, "HORIZONTAL:SCALE", format!("{v:E}")),
        );
    }
    if c.matches("HORizontal:DELay:TIMe").is_some() {
        return setting(c, out, &mut state.delay_s, Takes::Any, |out, v| {
            answer(out, "HORIZONTAL:DELAY:TIME", format!("{v:E}"))
        });
    }
    if c.matches("HORizontal:RECOrdlength").is_some() && c.query {
        let n = state.record_points();
        answer(out, "HORIZONTAL:RECORDLENGTH", n.to_string());
        return true;
    }
    if c.matches("HEADer").is_some() && !c.query {
        state.long_headers = on(&c.args);
        return true;
    }
    for accepted in [
        "VERBose",
        "SELect:CH#",
        "HORizontal:DELay:MODe",
        "TRIGger:A:TYPe",
        "TRIGger:A:EDGE:SOUrce",
        "TRIGger:A:EDGE:SLOpe",
        "TRIGger:A:LEVel:CH#",
        "ACQuire:STOPAfter",
        "DATa:ENCdg",
        "DATa:WIDth",
    ] {
        if c.matches(accepted).is_some() && !c.query {
            return true;
        }
    }
    if c.matches("ACQuire:MODe").is_some() {
        if c.args.to_ascii_uppercase().starts_with("SAM") {
            state.averages = 1;
        }
        return true;
    }
    if c.matches("ACQuire:NUMAVg").is_some() {
        if let Some(v) = value.filter(|v| (1.0..=10240.0).contains(v)) {
            state.averages = v as u32;
        }
        return true;
    }
    if c.matches("ACQuire:STATE").is_some() {
        if c.query {
            let running = u8::from(false);
            answer(out, "ACQUIRE:STATE", running.to_string());
        } else if on(&c.args) || c.args.eq_ignore_ascii_case("RUN") {
            state.arm();
        }
        return true;
    }
    if c.matches("DATa:SOUrce").is_some() {
        if let Some(n) = c
            .args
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
        if let Some(v) = value.filter(|v| *v >= 1.0) {
            state.wave_start = v as usize - 1;
        }
        return true;
    }
    if c.matches("DATa:STOP").is_some() {
        if let Some(v) = value.filter(|v| *v >= 1.0) {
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
