//! The simulated scope's front panel and memory: settings as the commands left them, the
//! acquisition state, and the record of the last shot turned into each dialect's codes.

use super::hardware::{Hardware, SCOPE_NOISE, hardware};
use super::output::SharedCodes;
use super::signal::Noise;
use super::source::MockSource;
use super::trigger_line::TriggerLine;
use crate::device::scope::{Dialect, SampleEncoding, VoltsFormula};
use std::collections::HashMap;
use std::sync::Arc;

pub(crate) const CHANNELS: usize = 4;

/// SCPI's -222 for a value outside `lo..=hi` (a hair of slack for values written in decimal).
fn out_of_range(what: &str, v: f64, lo: f64, hi: f64) -> Option<String> {
    if v < lo * (1.0 - 1e-9) || v > hi * (1.0 + 1e-9) {
        Some(format!(
            "-222,\"Data out of range; {what} {v:e} outside {lo:e} to {hi:e}\""
        ))
    } else {
        None
    }
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct Channel {
    pub volts_per_div: f64,
    pub offset_v: f64,
    /// Shown on screen (and so acquired); channel 1 alone at power-on, as on the DS1000Z.
    pub displayed: bool,
    /// The probe ratio the channel is set to: the mock's input is a 1X connection, so what it
    /// reports is the input times this, as a real scope's is.
    pub probe: f64,
}

/// How acquisitions make a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum AcquireType {
    Normal,
    Average,
    Peak,
    HighResolution,
}

/// How a Rigol `:WAV:DATA?` sends its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum WaveFormat {
    Byte,
    Word,
    Ascii,
}

/// Where an acquisition stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Acquisition {
    /// Free running, no single shot armed (a record may exist from before).
    Idle,
    /// Armed by a single-shot command; the next status poll sees the trigger.
    Armed,
    /// The record is complete and the scope stopped.
    Stopped,
}

/// The settings a record was sampled under: its time axis, its length, and (through the
/// noise, which follows the scale) the channel's scale and the averaging.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RecordKey {
    t0_s: f64,
    dt_s: f64,
    points: usize,
    volts_per_div: f64,
    averages: u32,
}

pub(crate) struct State {
    pub dialect: Dialect,
    pub hardware: Hardware,
    pub source: Arc<MockSource>,
    /// The memory depth: the most points a record may have (fewer at fast time bases).
    pub memory_depth: usize,
    /// The scale every channel starts at (after power-on and `*RST`).
    pub power_on_volts_per_div: f64,
    pub channels: [Channel; CHANNELS],
    pub seconds_per_div: f64,
    pub delay_s: f64,
    /// Acquisitions averaged in the current record: `average_count` in average mode, else 1.
    pub averages: u32,
    /// The count the average mode uses (kept while another mode is on, as scopes do).
    pub average_count: u32,
    pub acquire_type: AcquireType,
    /// Run (free running, `:RUN`) or stopped (`:STOP`, or after a single shot).
    pub running: bool,
    /// The trigger: source channel, level (volts) and whether it fires on a rising edge.
    pub trigger_source: u8,
    pub trigger_level_v: f64,
    pub trigger_rising: bool,
    pub acquisition: Acquisition,
    pub shot: u64,
    /// Volts of the current shot per channel, made when first read under the settings in its
    /// key, and its codes under the formula they were made with (a record is read many times,
    /// in chunks or again; settings changed since make it anew, so the preamble, which follows
    /// the settings, always describes the data).
    records: [Option<(RecordKey, Vec<f32>)>; CHANNELS],
    codes: [Option<(VoltsFormula, Arc<[u8]>)>; CHANNELS],
    /// Readout window and options, as each dialect's data commands set them.
    pub wave_source: u8,
    pub wave_start: usize,
    pub wave_stop: usize,
    pub long_headers: bool,
    /// Data queries read the screen (`:WAV:MODE NORM` on a DS1000Z, its power-on mode) rather
    /// than the memory: [`Hardware::screen_points`] points across the screen.
    pub screen_readout: bool,
    pub wave_format: WaveFormat,
    /// Settings kept only to be read back (see [`super::panel`]).
    pub panel: HashMap<String, String>,
    /// The rig's trigger output, when one is wired to this scope, and its edge count when the
    /// last single shot was armed: the shot triggers on the first edge after that.
    pub trigger_line: Option<TriggerLine>,
    edges_at_arm: u64,
}

/// How long a command that waits for the acquisition to complete (`*OPC?`, `*WAI`,
/// `:DIGitize`) waits for a wired trigger before giving up without completing it.
const WIRED_TRIGGER_WAIT: std::time::Duration = std::time::Duration::from_secs(30);

impl State {
    pub fn new(
        dialect: Dialect,
        source: Arc<MockSource>,
        memory_depth: usize,
        power_on_volts_per_div: f64,
    ) -> State {
        let hardware = hardware(dialect);
        State {
            dialect,
            hardware,
            source,
            memory_depth: memory_depth.clamp(1, hardware.max_record_points),
            power_on_volts_per_div,
            channels: std::array::from_fn(|i| Channel {
                volts_per_div: power_on_volts_per_div,
                offset_v: 0.0,
                displayed: i == 0,
                probe: 1.0,
            }),
            seconds_per_div: 5e-9,
            delay_s: 20e-9,
            averages: 1,
            average_count: 2,
            acquire_type: AcquireType::Normal,
            running: true,
            trigger_source: 1,
            trigger_level_v: 0.0,
            trigger_rising: true,
            acquisition: Acquisition::Idle,
            shot: 0,
            records: Default::default(),
            codes: Default::default(),
            wave_source: 1,
            wave_start: 0,
            wave_stop: usize::MAX,
            long_headers: false,
            screen_readout: dialect == Dialect::Rigol,
            wave_format: WaveFormat::Byte,
            panel: HashMap::new(),
            trigger_line: None,
            edges_at_arm: 0,
        }
    }

    /// Channel `n`'s probe ratio: its scale keeps the same screen (so its number changes with
    /// the ratio), as on the scopes. Returns false for a ratio outside 0.01..=1000.
    pub fn set_probe(&mut self, n: u8, ratio: f64) -> bool {
        if !(0.01..=1000.0).contains(&ratio) {
            return false;
        }
        let index = usize::from(n.clamp(1, CHANNELS as u8)) - 1;
        let c = &mut self.channels[index];
        c.volts_per_div *= ratio / c.probe;
        c.offset_v *= ratio / c.probe;
        c.probe = ratio;
        self.codes[index] = None;
        true
    }

    /// The acquisition type, and with it how many acquisitions a record averages.
    pub fn set_acquire_type(&mut self, kind: AcquireType) {
        self.acquire_type = kind;
        self.averages = if kind == AcquireType::Average {
            self.average_count
        } else {
            1
        };
    }

    /// The average count (rounded and clamped to the instrument's), used in average mode.
    /// Returns the count applied.
    pub fn set_average_count(&mut self, count: u32) -> u32 {
        self.average_count = self.hardware.limits.applied_averages(count.max(2));
        if self.acquire_type == AcquireType::Average {
            self.averages = self.average_count;
        }
        self.average_count
    }

    /// Apply a time base as the instrument would: its step, clamped to its range; the error
    /// a value outside the range puts in the queue (none inside it).
    pub fn set_seconds_per_div(&mut self, v: f64) -> Option<String> {
        let l = self.hardware.limits;
        self.seconds_per_div = l.applied_seconds_per_div(v);
        out_of_range("time base", v, l.min_seconds_per_div, l.max_seconds_per_div)
    }

    /// Apply a vertical scale as the instrument would (see [`Self::set_seconds_per_div`]); the
    /// range scales with the probe ratio, as the scopes' does.
    pub fn set_volts_per_div(&mut self, n: u8, v: f64) -> Option<String> {
        let l = self.hardware.limits;
        let index = usize::from(n.clamp(1, CHANNELS as u8)) - 1;
        let probe = self.channels[index].probe;
        let applied = l.applied_volts_per_div(v / probe) * probe;
        self.channels[index].volts_per_div = applied;
        out_of_range(
            "vertical scale",
            v,
            l.min_volts_per_div * probe,
            l.max_volts_per_div * probe,
        )
    }

    pub fn channel(&mut self, n: u8) -> Option<&mut Channel> {
        self.channels.get_mut(usize::from(n).checked_sub(1)?)
    }

    /// Points in the current record: the screen's span at the fastest rate, or the depth; a
    /// screen readout has the screen's points whatever the time base.
    pub fn record_points(&self) -> usize {
        if self.screen_readout {
            return self.hardware.screen_points;
        }
        self.hardware
            .record_points(self.seconds_per_div, self.memory_depth)
    }

    /// The sample interval: the screen's span over the record's points (never shorter than
    /// the ADC's period, as the point count says).
    pub fn dt_s(&self) -> f64 {
        self.seconds_per_div * self.hardware.divisions / self.record_points() as f64
    }

    /// Time of the first point: the record spans the screen, whose centre is `delay` after the trigger.
    pub fn t0_s(&self) -> f64 {
        self.delay_s - self.seconds_per_div * self.hardware.divisions / 2.0
    }

    /// Arm a single shot: a new record replaces the old one.
    pub fn arm(&mut self) {
        self.shot += 1;
        self.records = Default::default();
        self.codes = Default::default();
        self.acquisition = Acquisition::Armed;
        self.edges_at_arm = self.trigger_line.as_ref().map_or(0, TriggerLine::edges);
    }

    /// Whether the armed shot has had its trigger: always without a wired trigger (the scene
    /// is lit by a pulser that runs by itself), else an edge since arming.
    fn triggered(&self) -> bool {
        self.trigger_line
            .as_ref()
            .is_none_or(|line| line.edges() > self.edges_at_arm)
    }

    /// A status poll: an armed scope triggers between two polls, so the driver polls at least
    /// twice; with a wired trigger it stays armed until the rig's edge came.
    pub fn poll(&mut self) -> Acquisition {
        let seen = self.acquisition;
        if seen == Acquisition::Armed && self.triggered() {
            self.acquisition = Acquisition::Stopped;
        }
        seen
    }

    /// Wait for an armed acquisition to complete (`*OPC?`, `*WAI`, `:DIGitize`): at once
    /// without a wired trigger, else when the rig's edge comes (up to a bound). Whether the
    /// scope is no longer armed.
    pub fn complete(&mut self) -> bool {
        if self.acquisition == Acquisition::Armed {
            if let Some(line) = &self.trigger_line
                && !line.wait_beyond(self.edges_at_arm, WIRED_TRIGGER_WAIT)
            {
                return false;
            }
            self.acquisition = Acquisition::Stopped;
        }
        true
    }

    /// Stop an armed acquisition at once, trigger or not (`:STOP`, `:TFORce`): the record is
    /// what the memory holds.
    pub fn finish(&mut self) {
        if self.acquisition == Acquisition::Armed {
            self.acquisition = Acquisition::Stopped;
        }
    }

    /// The dialect's code-to-volts formula for channel `n`'s settings, as its preamble tells it.
    pub fn formula(&self, n: u8) -> VoltsFormula {
        let c = self.channels[usize::from(n.clamp(1, CHANNELS as u8)) - 1];
        match self.dialect {
            // Code 127 is the screen centre, which shows -offset; 25 codes per division.
            Dialect::Rigol => {
                let y_increment = c.volts_per_div / 25.0;
                VoltsFormula::Rigol {
                    y_increment,
                    // Whole codes, as the scope reports it (`:WAV:YOR?` is an integer).
                    y_origin: (c.offset_v / y_increment).round(),
                    y_reference: 127.0,
                }
            }
            Dialect::Keysight => VoltsFormula::Keysight {
                y_increment: c.volts_per_div * 8.0 / 256.0,
                y_origin: c.offset_v,
                y_reference: 128.0,
            },
            Dialect::Siglent => VoltsFormula::Siglent {
                volts_per_div: c.volts_per_div,
                offset_v: c.offset_v,
            },
            Dialect::Tektronix => VoltsFormula::Tektronix {
                y_mult: c.volts_per_div / 25.0,
                y_off: 0.0,
                y_zero: c.offset_v,
            },
        }
    }

    /// Codes of points `start..start + count` of channel `n`'s current record, shared with the
    /// record (a data query answers them without a copy). The light falls on channel 1; the
    /// others see only noise.
    pub fn codes(&mut self, n: u8, start: usize, count: usize) -> SharedCodes {
        let index = usize::from(n.clamp(1, CHANNELS as u8)) - 1;
        let formula = self.formula(n);
        let key = RecordKey {
            t0_s: self.t0_s(),
            dt_s: self.dt_s(),
            points: self.record_points(),
            volts_per_div: self.channels[index].volts_per_div,
            averages: self.averages,
        };
        let record_fresh = matches!(&self.records[index], Some((k, _)) if *k == key);
        if !record_fresh {
            // The noise of this channel's scale; the noise keyed by shot and channel.
            let noise = Noise {
                v_rms: SCOPE_NOISE.v_rms(key.volts_per_div),
                seed: self.source.seed,
                shot: self.shot * CHANNELS as u64 + index as u64,
            };
            let volts = self
                .source
                .signal
                // Each sample is centred on its time, so the first one on t0.
                .acquire(
                    key.t0_s,
                    key.dt_s,
                    key.points,
                    noise,
                    key.averages,
                    index == 0,
                )
                .into_iter()
                .map(|v| v as f32)
                .collect();
            self.records[index] = Some((key, volts));
            self.codes[index] = None;
        }
        let fresh = matches!(&self.codes[index], Some((f, _)) if *f == formula);
        if !fresh {
            let Some((_, volts)) = &self.records[index] else {
                return SharedCodes {
                    data: Arc::from(&[][..]),
                    range: 0..0,
                };
            };
            let encoding = match self.dialect {
                Dialect::Rigol | Dialect::Keysight => SampleEncoding::U8,
                Dialect::Siglent | Dialect::Tektronix => SampleEncoding::I8,
            };
            let probe = self.channels[index].probe;
            let codes: Arc<[u8]> = volts
                .iter()
                .map(|&v| {
                    let code = formula.code_for(f64::from(v) * probe).round();
                    match encoding {
                        SampleEncoding::U8 => code.clamp(0.0, 255.0) as u8,
                        _ => code.clamp(-128.0, 127.0) as i8 as u8,
                    }
                })
                .collect();
            self.codes[index] = Some((formula, codes));
        }
        let data = match &self.codes[index] {
            Some((_, codes)) => codes.clone(),
            None => Arc::from(&[][..]),
        };
        let end = start.saturating_add(count).min(data.len());
        SharedCodes {
            range: start.min(end)..end,
            data,
        }
    }
}
