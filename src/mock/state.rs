//! The simulated scope's front panel and memory: settings as the commands left them, the
//! acquisition state, and the record of the last shot turned into each dialect's codes.

use super::hardware::{Hardware, SCOPE_NOISE, hardware};
use super::output::SharedCodes;
use super::signal::Noise;
use super::source::MockSource;
use crate::device::scope::{Dialect, SampleEncoding, VoltsFormula};
use std::sync::Arc;

pub(crate) const CHANNELS: usize = 4;

#[derive(Debug, Clone, Copy)]
pub(crate) struct Channel {
    pub volts_per_div: f64,
    pub offset_v: f64,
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
    pub averages: u32,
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
}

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
            channels: [Channel {
                volts_per_div: power_on_volts_per_div,
                offset_v: 0.0,
            }; CHANNELS],
            seconds_per_div: 5e-9,
            delay_s: 20e-9,
            averages: 1,
            acquisition: Acquisition::Idle,
            shot: 0,
            records: Default::default(),
            codes: Default::default(),
            wave_source: 1,
            wave_start: 0,
            wave_stop: usize::MAX,
            long_headers: false,
        }
    }

    pub fn channel(&mut self, n: u8) -> Option<&mut Channel> {
        self.channels.get_mut(usize::from(n).checked_sub(1)?)
    }

    /// Points in the current record: the screen's span at the fastest rate, or the depth.
    pub fn record_points(&self) -> usize {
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
    }

    /// A status poll: an armed scope triggers between two polls, so the driver polls at least twice.
    pub fn poll(&mut self) -> Acquisition {
        let seen = self.acquisition;
        if seen == Acquisition::Armed {
            self.acquisition = Acquisition::Stopped;
        }
        seen
    }

    /// Complete an armed acquisition at once (for `*OPC?`-style waits).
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
                    y_origin: c.offset_v / y_increment,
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
            let codes: Arc<[u8]> = volts
                .iter()
                .map(|&v| {
                    let code = formula.code_for(f64::from(v)).round();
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
