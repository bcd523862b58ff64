//! Mock oscilloscopes: simulated instruments that speak each dialect's SCPI over plain bytes, with
//! waveforms computed from a rendered scene through the `scope-photodiode` sensor's front end
//! ([`source`]), sampled at the rates and record lengths the dialect's real instrument has, with
//! noise that follows the vertical scale ([`hardware`]).
//!
//! Besides each dialect's commands, every mock answers `TPRF:PROVenance?` with one line of JSON
//! (the [`Provenance`](crate::capture::Provenance): scene, its hash, render seed, front end, noise model), so a capture over
//! TCP can record what the server simulated; real instruments answer it with an error.
//!
//! A [`MockScope`] is the instrument side of a connection: write command bytes to it and read
//! its replies, an empty read being `TimedOut` as a silent instrument is. Put it behind a
//! `MemoryTransport`, a framed pipe, the TCP [`server`], or the VXI-11 and HiSLIP servers
//! ([`vxi11_server`], [`hislip_server`]), the VXI-11 portmapper also answering on UDP
//! ([`udp_portmapper`]) and a DNS-SD responder advertising them ([`mdns_responder`]), as a LAN
//! scan (`tprf devices --lan`) finds real instruments. Every byte written to it is untrusted:
//! lines, queued replies and records are bounded, and nothing a client sends can make it panic.
//!
//! The mock ams TMF882x rig is here too: its text stream ([`tmf882x_text`]), the faults it can
//! inject ([`text_faults`]), and its pseudo-terminal server ([`pty_rig`], Unix); and the mock of
//! tprf's own rig speaking the firmware's binary protocol ([`rig`], its faults [`rig_faults`]),
//! the real firmware core against the simulated board, whose pulser's trigger output can be
//! wired to a mock scope's trigger input ([`trigger_line`]).

mod datagram_server;
pub mod hardware;
mod header;
pub mod hislip_server;
mod keysight;
pub mod mdns_responder;
mod output;
mod panel;
#[cfg(unix)]
pub mod pty_rig;
pub mod rig;
pub mod rig_faults;
mod rigol;
pub mod server;
mod siglent;
pub mod signal;
pub mod source;
mod state;
mod tektronix;
pub mod text_faults;
pub mod tmf882x_text;
pub mod trigger_line;
pub mod udp_portmapper;
pub mod vxi11_server;

pub use source::MockSource;

use crate::device::scope::{Dialect, VoltsFormula};
use header::Command;
use output::Output;
use state::State;
use std::io::{self, Read, Write};
use std::sync::Arc;

/// The simulated oscilloscopes, one per supported dialect: the names `mock::NAME` accepts.
pub const MOCK_DEVICES: &[(&str, &str)] = &[
    ("rigol-ds1000z", "Rigol DS1000Z dialect"),
    ("siglent-sds", "Siglent SDS (X-E generation) dialect"),
    ("keysight-infiniivision", "Keysight InfiniiVision dialect"),
    ("tektronix", "Tektronix dialect"),
];

/// The listed names as an error hint gives them: "mock::a, mock::b or mock::c".
pub fn listed_mock_names() -> String {
    let names: Vec<String> = MOCK_DEVICES
        .iter()
        .map(|(name, _)| format!("mock::{name}"))
        .collect();
    match names.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// Bounds on what a client can make a mock hold.
#[derive(Debug, Clone, Copy)]
pub struct MockLimits {
    /// A command line longer than this is dropped (with an error in the error queue).
    pub max_line_bytes: usize,
    /// Replies waiting to be read; queries beyond it are dropped until the client reads.
    pub max_pending_reply_bytes: usize,
    /// Points per record; the record size the `points` option may ask for.
    pub max_record_points: usize,
}

impl Default for MockLimits {
    fn default() -> Self {
        MockLimits {
            max_line_bytes: 4096,
            max_pending_reply_bytes: 64 << 20,
            // The deepest of the four instruments (the MSO44's 31.25 M points).
            max_record_points: 31_250_000,
        }
    }
}

/// A simulated oscilloscope of one dialect.
pub struct MockScope {
    state: State,
    limits: MockLimits,
    input: Vec<u8>,
    /// Dropping the rest of an over-long line until its newline.
    discarding: bool,
    out: Output,
    /// `*ESE`: which event status bits set the status byte's summary bit.
    event_enable: u8,
    /// An error to put in the queue once shot N is armed (for testing clients' error checks).
    error_after_shot: Option<(u64, String)>,
}

impl MockScope {
    /// A mock whose memory depth is `record_points` (clamped to its instrument's), its
    /// channels starting at the scale an autoscale would pick for the source's pulse.
    pub fn new(dialect: Dialect, source: Arc<MockSource>, record_points: usize) -> MockScope {
        Self::with_limits(dialect, source, record_points, MockLimits::default())
    }

    /// Start every channel at `volts_per_div` instead (clamped to the instrument's range), as
    /// after `*RST`.
    pub fn with_power_on_scale(mut self, volts_per_div: f64) -> MockScope {
        let h = self.state.hardware;
        let v = if volts_per_div.is_finite() && volts_per_div > 0.0 {
            volts_per_div.clamp(h.min_volts_per_div, h.max_volts_per_div)
        } else {
            h.auto_volts_per_div(self.state.source.signal.peak_v())
        };
        let (dialect, source, depth) = (
            self.state.dialect,
            self.state.source.clone(),
            self.state.memory_depth,
        );
        let line = self.state.trigger_line.take();
        self.state = State::new(dialect, source, depth, v);
        self.state.trigger_line = line;
        self
    }

    /// Wire the trigger input to a rig's trigger output: a single shot then triggers on the
    /// rig's next edge, and only then (see [`trigger_line`]).
    pub fn with_trigger_line(mut self, line: trigger_line::TriggerLine) -> MockScope {
        self.state.trigger_line = Some(line);
        self
    }

    /// The scale channels start at.
    pub fn power_on_volts_per_div(&self) -> f64 {
        self.state.power_on_volts_per_div
    }

    pub fn with_limits(
        dialect: Dialect,
        source: Arc<MockSource>,
        record_points: usize,
        limits: MockLimits,
    ) -> MockScope {
        let points = record_points.clamp(1, limits.max_record_points.max(1));
        let scale = hardware::hardware(dialect).auto_volts_per_div(source.signal.peak_v());
        MockScope {
            state: State::new(dialect, source, points, scale),
            limits,
            input: Vec::new(),
            discarding: false,
            out: Output::new(limits.max_pending_reply_bytes),
            event_enable: 0,
            error_after_shot: None,
        }
    }

    /// Put `message` (`code,"text"`) in the error queue once shot `shot` (1-based) is armed, as
    /// an instrument reports a fault during an acquisition: what a client's check of the queue
    /// after a capture must find.
    pub fn with_error_after_shot(mut self, shot: u64, message: String) -> MockScope {
        self.error_after_shot = Some((shot, message));
        self
    }

    pub fn dialect(&self) -> Dialect {
        self.state.dialect
    }

    /// What the scope says to `*IDN?`; the serial number says it is simulated.
    pub fn identity(&self) -> &'static str {
        match self.state.dialect {
            Dialect::Rigol => "RIGOL TECHNOLOGIES,DS1054Z,MOCK-TPRF-0001,00.04.05.SP2",
            Dialect::Siglent => "Siglent Technologies,SDS1202X-E,MOCK-TPRF-0002,8.2.6.1.37R9",
            Dialect::Keysight => "KEYSIGHT TECHNOLOGIES,DSOX3024T,MOCK-TPRF-0003,07.50.2021102830",
            Dialect::Tektronix => "TEKTRONIX,MSO44,MOCK-TPRF-0004,CF:91.1CT FV:1.34.3",
        }
    }

    /// Bytes of replies not yet read.
    pub fn pending_reply_bytes(&self) -> usize {
        self.out.pending()
    }

    /// Send every queued reply to `sink` without copying it first: a waveform block goes from
    /// the shot's codes to the socket in one vectored write.
    pub fn write_replies_to(&mut self, sink: &mut impl Write) -> io::Result<()> {
        self.out.write_to(sink)
    }

    fn push_error(&mut self, message: String) {
        self.out.push_error(message);
    }

    fn reply(&mut self, text: &str) {
        self.out.reply(text);
    }

    fn execute_line(&mut self, line: &[u8]) {
        let Ok(text) = std::str::from_utf8(line) else {
            self.push_error("-101,\"Invalid character\"".into());
            return;
        };
        // Several units may share a line, each header completed by the compound-header rule.
        for command in header::program_message_units(text) {
            self.execute(&command);
        }
    }

    fn execute(&mut self, c: &Command) {
        if self.common(c) {
            return;
        }
        let handled = match self.state.dialect {
            Dialect::Rigol => rigol::handle(&mut self.state, &mut self.out, c),
            Dialect::Siglent => siglent::handle(&mut self.state, &mut self.out, c),
            Dialect::Keysight => keysight::handle(&mut self.state, &mut self.out, c),
            Dialect::Tektronix => tektronix::handle(&mut self.state, &mut self.out, c),
        };
        if !handled {
            // A real scope answers an unknown query with silence and an error in its queue.
            let name: String = c.header.chars().take(40).collect();
            self.push_error(format!("-113,\"Undefined header; {name}\""));
        }
        if let Some((shot, _)) = &self.error_after_shot
            && self.state.shot >= *shot
            && let Some((_, message)) = self.error_after_shot.take()
        {
            self.push_error(message);
        }
    }

    /// IEEE 488.2 common commands and the error queue, the same in every dialect.
    fn common(&mut self, c: &Command) -> bool {
        if c.matches("*IDN").is_some() && c.query {
            let id = self.identity();
            self.reply(id);
        } else if c.matches("*OPC").is_some() {
            // A query answers only once the acquisition is complete (IEEE 488.2): a wired
            // trigger that never comes leaves it unanswered, as a real scope does.
            if self.state.complete() && c.query {
                self.reply("1");
            }
        } else if c.matches("*RST").is_some() {
            let (dialect, source, depth, scale) = (
                self.state.dialect,
                self.state.source.clone(),
                self.state.memory_depth,
                self.state.power_on_volts_per_div,
            );
            // *RST resets the panel, not the cables: a wired trigger stays wired.
            let line = self.state.trigger_line.take();
            self.state = State::new(dialect, source, depth, scale);
            self.state.trigger_line = line;
        } else if c.matches("*CLS").is_some() {
            self.out.errors.clear();
            self.out.event_status = 0;
        } else if c.matches("*ESR").is_some() && c.query {
            let esr = std::mem::take(&mut self.out.event_status);
            self.reply(&esr.to_string());
        } else if c.matches("*STB").is_some() && c.query {
            // Bit 2: the error queue is not empty (SCPI-99); bit 5: an enabled event is set.
            let stb = (u8::from(!self.out.errors.is_empty()) << 2)
                | (u8::from(self.out.event_status & self.event_enable != 0) << 5);
            self.reply(&stb.to_string());
        } else if c.matches("*ESE").is_some() {
            if c.query {
                let ese = self.event_enable;
                self.reply(&ese.to_string());
            } else if let Some(v) = number_arg(&c.args).filter(|v| (0.0..=255.0).contains(v)) {
                self.event_enable = v as u8;
            }
        } else if c.matches("*TST").is_some() && c.query {
            self.reply("0");
        } else if c.matches("SYSTem:VERSion").is_some() && c.query {
            self.reply("1999.0");
        } else if c.matches("*WAI").is_some() {
            self.state.complete();
        } else if c.matches("TPRF:PROVenance").is_some() && c.query {
            // One line: serde_json escapes newlines inside strings.
            match serde_json::to_string(&self.state.source.provenance) {
                Ok(json) => self.reply(&json),
                Err(e) => self.push_error(format!("-300,\"Device-specific error; {e}\"")),
            }
        } else if (c.matches("SYSTem:ERRor").is_some() || c.matches("SYSTem:ERRor:NEXT").is_some())
            && c.query
        {
            let next = self.out.next_error();
            self.reply(&next);
        } else {
            return false;
        }
        true
    }
}

/// A numeric setting that takes any finite number (an offset, a delay, a level) kept in
/// `slot`: the query answers with `reply(out, value)` in the dialect's own form, the command
/// stores its number. The pattern every dialect's offset, delay and level share, written once
/// (scales round and clamp: [`scale_setting`]).
pub(crate) fn setting(
    c: &Command,
    out: &mut Output,
    slot: &mut f64,
    reply: impl FnOnce(&mut Output, f64),
) -> bool {
    if c.query {
        reply(out, *slot);
    } else if let Some(v) = number_arg(&c.args) {
        *slot = v;
    }
    true
}

/// Which scale a [`scale_setting`] sets.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Scale {
    /// Seconds per division.
    Time,
    /// Channel `n`'s volts per division.
    Volts(u8),
}

/// A scale applied as the instrument applies it: rounded to its steps and clamped to its range,
/// a value outside the range answered with -222 in the error queue (see
/// [`State::set_seconds_per_div`]); the query answers with `reply(out, value)` in the dialect's
/// form. `false` for a channel the scope does not have.
pub(crate) fn scale_setting(
    c: &Command,
    out: &mut Output,
    state: &mut State,
    scale: Scale,
    reply: impl FnOnce(&mut Output, f64),
) -> bool {
    let current = match scale {
        Scale::Time => state.seconds_per_div,
        Scale::Volts(n) => match state.channel(n) {
            Some(ch) => ch.volts_per_div,
            None => return false,
        },
    };
    if c.query {
        reply(out, current);
    } else if let Some(v) = number_arg(&c.args).filter(|v| *v > 0.0) {
        let error = match scale {
            Scale::Time => state.set_seconds_per_div(v),
            Scale::Volts(n) => state.set_volts_per_div(n, v),
        };
        if let Some(e) = error {
            out.push_error(e);
        }
    } else {
        let name: String = c.header.chars().take(40).collect();
        out.push_error(format!("-224,\"Illegal parameter value; {name}\""));
    }
    true
}

/// The ten-field preamble of Keysight's `:WAVeform:PREamble?` (format, type, points, count,
/// xincrement, xorigin, xreference, yincrement, yorigin, yreference) for the wave source's
/// record, every number signed (`+0,+0,+1200,...`). `None` for another dialect's formula.
pub(crate) fn ten_field_preamble(state: &State) -> Option<String> {
    let (points, dt, t0) = (state.record_points(), state.dt_s(), state.t0_s());
    match state.formula(state.wave_source) {
        VoltsFormula::Keysight {
            y_increment,
            y_origin,
            y_reference,
        } => Some(format!(
            "+0,+0,+{points},+1,{dt:+e},{t0:+e},+0,{y_increment:+e},{y_origin:+e},+{y_reference}"
        )),
        _ => None,
    }
}

/// A `CHANnel<n>` or `CHAN<n>` argument (`:WAV:SOUR CHAN1`), channels 1 to 4.
pub(crate) fn channel_arg(args: &str) -> Option<u8> {
    let arg = args.trim().to_ascii_uppercase();
    arg.strip_prefix("CHANNEL")
        .or_else(|| arg.strip_prefix("CHAN"))
        .and_then(|d| d.parse::<u8>().ok())
        .filter(|n| (1..=4).contains(n))
}

/// Parse a number argument, tolerating a unit suffix (`0.5V`, `5E-9S`).
pub(crate) fn number_arg(args: &str) -> Option<f64> {
    let text = args
        .trim()
        .trim_end_matches(|c: char| c.is_ascii_alphabetic() || c == '/');
    text.parse::<f64>().ok().filter(|v| v.is_finite())
}

impl Write for MockScope {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        for &byte in buf {
            if byte == b'\n' {
                if self.discarding {
                    self.discarding = false;
                } else {
                    let line = std::mem::take(&mut self.input);
                    self.execute_line(&line);
                }
                continue;
            }
            if self.discarding {
                continue;
            }
            if self.input.len() >= self.limits.max_line_bytes {
                self.input.clear();
                self.discarding = true;
                self.push_error("-223,\"Too much data: command line too long\"".into());
                continue;
            }
            self.input.push(byte);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Read for MockScope {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.out.pending() == 0 {
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                "the mock scope has nothing to send",
            ));
        }
        Ok(self.out.read_into(buf))
    }
}

#[cfg(test)]
mod tests {
    use super::signal::AnalogSignal;
    use super::*;
    use crate::capture::{Provenance, SignalModel};
    use proptest::prelude::*;

    #[test]
    fn every_mock_name_is_a_valid_resource() {
        use crate::device::resource::{Resource, parse};
        for (name, _) in MOCK_DEVICES {
            let text = format!("mock::{name}");
            assert_eq!(
                parse(&text),
                Ok(Resource::Mock {
                    name: (*name).to_string()
                })
            );
        }
    }

    #[test]
    fn the_hint_names_every_listed_mock_once() {
        assert_eq!(
            listed_mock_names(),
            "mock::rigol-ds1000z, mock::siglent-sds, mock::keysight-infiniivision or mock::tektronix"
        );
    }

    fn tiny_source() -> Arc<MockSource> {
        let model = SignalModel::default();
        Arc::new(MockSource {
            signal: AnalogSignal::from_tprf(6e-9, 3e-11, &[1e-3; 20], model),
            provenance: Provenance {
                scene: "test".into(),
                scene_sha256: String::new(),
                samples_per_pixel: 0,
                render_seed: 0,
                signal_model: Some(model),
                sensor: None,
                scope_noise: None,
                rig: None,
            },
            seed: 0,
        })
    }

    #[test]
    fn the_provenance_query_answers_one_line_of_json_that_reads_back() {
        let mut scope = MockScope::new(Dialect::Keysight, tiny_source(), 100);
        scope.write_all(b"TPRF:PROV?\n").unwrap();
        let reply = String::from_utf8(drain(&mut scope)).unwrap();
        assert_eq!(reply.lines().count(), 1, "{reply}");
        let back: Provenance = serde_json::from_str(reply.trim()).unwrap();
        assert_eq!(back, scope.state.source.provenance);
    }

    #[test]
    fn a_record_read_again_after_a_new_time_base_matches_its_preamble() {
        use crate::device::scope::{Oscilloscope, Timebase, driver_for};
        use crate::device::transport::memory::MemoryTransport;
        let scope = MockScope::new(Dialect::Keysight, tiny_source(), 100_000);
        let mut driver = driver_for(Dialect::Keysight, MemoryTransport::new(scope, "mock::t"));
        let at = |seconds_per_div| Timebase {
            seconds_per_div,
            delay_s: 0.0,
        };
        driver.set_timebase(&at(1e-6)).unwrap();
        driver.single().unwrap();
        driver
            .wait_for_trigger(std::time::Duration::from_secs(1))
            .unwrap();
        let (slow, raw) = driver.read_raw(1).unwrap();
        assert_eq!((slow.points, raw.len()), (50_000, 50_000));
        // 5 ns/div without a new shot: the preamble says 250 points, and so do the data (the
        // driver refuses a block of another length).
        driver.set_timebase(&at(5e-9)).unwrap();
        let (fast, raw) = driver.read_raw(1).unwrap();
        assert_eq!((fast.points, raw.len()), (250, 250));
        assert!((fast.dt_s - 2e-10).abs() < 1e-15);
    }

    #[test]
    fn the_siglent_descriptor_says_what_its_text_replies_say_and_follows_wfsu() {
        use crate::device::scope::siglent::{
            descriptor_commands, parse_preamble, preamble_from_descriptor, preamble_queries,
        };
        use crate::device::scope::{VoltsFormula, wavedesc};
        use crate::device::scpi::ScpiPort;
        use crate::device::transport::memory::MemoryTransport;
        let scope = MockScope::new(Dialect::Siglent, tiny_source(), 100_000);
        let mut port = ScpiPort::new(MemoryTransport::new(scope, "mock::siglent"));
        // Every field away from its power-on value, and a window left over from a chunk.
        port.send_lines(&[
            "C1:VDIV 2E-2V",
            "C1:OFST -3E-2V",
            "TDIV 1E-6S",
            "TRDL 2E-7S",
            "WFSU SP,0,NP,1000,FP,500",
        ])
        .unwrap();
        let read_descriptor = |port: &mut ScpiPort<_>, commands: &[String]| {
            port.send_lines(commands).unwrap();
            let prefix = port.read_until(b'#', 256, "DESC").unwrap();
            assert_eq!(prefix, b"C1:WF DESC,");
            let mut block = Vec::new();
            assert_eq!(port.read_block_into(&mut block, 4096, "DESC").unwrap(), 346);
            block
        };
        // The descriptor describes the window: without the driver's WFSU it is refused.
        let stale = read_descriptor(&mut port, &["C1:WF? DESC".to_string()]);
        let err = wavedesc::parse(&stale, 1).unwrap_err().to_string();
        assert!(err.contains("FIRST_POINT"), "{err}");
        let block = read_descriptor(&mut port, &descriptor_commands(1));
        let from_desc = preamble_from_descriptor(&wavedesc::parse(&block, 1).unwrap());
        let mut text = String::new();
        for query in preamble_queries(1) {
            text.push_str(&port.query(&query).unwrap());
            text.push('\n');
        }
        let from_text = parse_preamble(&text).unwrap();
        assert_eq!((from_desc.points, from_text.points), (14_000, 14_000));
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1e-12);
        assert!(
            close(from_desc.dt_s, from_text.dt_s),
            "{from_desc:?} {from_text:?}"
        );
        assert!(
            close(from_desc.t0_s, from_text.t0_s),
            "{from_desc:?} {from_text:?}"
        );
        let (
            VoltsFormula::Siglent {
                volts_per_div: a,
                offset_v: b,
            },
            VoltsFormula::Siglent {
                volts_per_div: c,
                offset_v: d,
            },
        ) = (from_desc.formula, from_text.formula)
        else {
            panic!("not the Siglent formula");
        };
        assert!(close(a, 0.02) && close(c, 0.02) && close(b, -0.03) && close(d, -0.03));
    }

    #[test]
    fn channels_start_at_the_autoscale_of_the_pulse_and_rst_restores_it() {
        let source = tiny_source();
        let peak = source.signal.peak_v();
        let mut scope = MockScope::new(Dialect::Rigol, source, 100);
        let start = scope.power_on_volts_per_div();
        assert_eq!(
            start,
            hardware::hardware(Dialect::Rigol).auto_volts_per_div(peak)
        );
        scope
            .write_all(b":CHAN1:SCAL 0.5\n*RST\n:CHAN1:SCAL?\n")
            .unwrap();
        let reply = String::from_utf8(drain(&mut scope)).unwrap();
        assert_eq!(reply.trim().parse::<f64>().unwrap(), start);
        let fixed = MockScope::new(Dialect::Rigol, tiny_source(), 100).with_power_on_scale(0.2);
        assert_eq!(fixed.power_on_volts_per_div(), 0.2);
    }

    fn drain(scope: &mut MockScope) -> Vec<u8> {
        let mut all = Vec::new();
        let mut buf = [0u8; 4096];
        while let Ok(n) = scope.read(&mut buf) {
            all.extend_from_slice(&buf[..n]);
        }
        all
    }

    #[test]
    fn an_over_long_line_is_dropped_and_the_next_command_still_works() {
        let limits = MockLimits {
            max_line_bytes: 64,
            ..MockLimits::default()
        };
        let mut scope = MockScope::with_limits(Dialect::Rigol, tiny_source(), 100, limits);
        scope.write_all(&[b'A'; 10_000]).unwrap();
        scope.write_all(b"*IDN?\n*IDN?\nSYST:ERR?\n").unwrap();
        let reply = String::from_utf8(drain(&mut scope)).unwrap();
        let lines: Vec<&str> = reply.lines().collect();
        // The long line swallowed the first *IDN? (same line); the second is answered.
        assert_eq!(lines.len(), 2, "{reply}");
        assert!(lines[0].starts_with("RIGOL TECHNOLOGIES"));
        assert!(lines[1].starts_with("-223"), "{reply}");
    }

    #[test]
    fn unanswered_replies_are_bounded() {
        let limits = MockLimits {
            max_pending_reply_bytes: 1000,
            ..MockLimits::default()
        };
        let mut scope = MockScope::with_limits(Dialect::Keysight, tiny_source(), 400, limits);
        for _ in 0..100 {
            scope.write_all(b":WAV:DATA?\n").unwrap();
        }
        assert!(scope.pending_reply_bytes() <= 1000);
    }

    proptest! {
        #[test]
        fn arbitrary_client_bytes_never_panic_and_stay_bounded(
            chunks in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..200), 0..20),
            dialect in 0usize..4,
        ) {
            let limits = MockLimits {
                max_line_bytes: 128,
                max_pending_reply_bytes: 4096,
                max_record_points: 1000,
            };
            let mut scope = MockScope::with_limits(Dialect::ALL[dialect], tiny_source(), 5000, limits);
            for chunk in &chunks {
                scope.write_all(chunk).unwrap();
                prop_assert!(scope.pending_reply_bytes() <= 4096);
                prop_assert!(scope.input.len() <= 128);
            }
            drain(&mut scope);
        }

        #[test]
        fn command_shaped_noise_never_panics(
            lines in proptest::collection::vec("[:*A-Za-z0-9?, .;#-]{0,40}", 0..30),
            dialect in 0usize..4,
        ) {
            let mut scope = MockScope::new(Dialect::ALL[dialect], tiny_source(), 500);
            for line in &lines {
                scope.write_all(line.as_bytes()).unwrap();
                scope.write_all(b"\n").unwrap();
            }
            drain(&mut scope);
        }
    }
}
