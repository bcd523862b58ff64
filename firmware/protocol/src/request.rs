//! Requests, host to firmware: identify, pulse configuration, arm/disarm, fire, trigger output,
//! histogram streaming, status and the heartbeat that feeds the firmware's watchdog.

use crate::error::{DecodeError, EncodeError};
use crate::frame::{RawFrame, decode_frame, encode_frame};
use crate::wire::{Reader, Writer, expect_len};

/// A pulse burst: `count` pulses of `width_ns`, one every `period_ns`. The firmware refuses a
/// configuration outside its safety limits whatever the host asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PulseConfig {
    pub width_ns: u32,
    pub period_ns: u32,
    pub count: u32,
}

/// When the trigger output fires relative to the laser pulses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum TriggerMode {
    Off = 0,
    /// One trigger pulse before every laser pulse.
    EveryPulse = 1,
    /// One trigger pulse before the first laser pulse of a burst.
    FirstPulse = 2,
}

impl TriggerMode {
    fn from_u8(v: u8) -> Result<TriggerMode, DecodeError> {
        match v {
            0 => Ok(TriggerMode::Off),
            1 => Ok(TriggerMode::EveryPulse),
            2 => Ok(TriggerMode::FirstPulse),
            _ => Err(DecodeError::BadField {
                field: "trigger.mode",
                value: v as u32,
            }),
        }
    }
}

/// The trigger output (to a scope): it rises `lead_ns` before the laser pulse it announces and
/// stays active for `width_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TriggerConfig {
    pub mode: TriggerMode,
    pub lead_ns: u32,
    pub width_ns: u32,
    pub active_high: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Request {
    Identify,
    SetPulse(PulseConfig),
    Arm,
    Disarm,
    /// Run the configured burst once (armed only).
    Fire,
    SetTrigger(TriggerConfig),
    /// Stream TMF882x histograms: `spad_map` is the sensor's SPAD map id (which zones),
    /// `rate_hz` the frame rate.
    StartStream {
        spad_map: u8,
        rate_hz: u16,
    },
    StopStream,
    GetStatus,
    /// Keeps the watchdog fed; any request does, this one does nothing else.
    Heartbeat,
}

pub(crate) mod kind {
    pub const IDENTIFY: u8 = 0x01;
    pub const SET_PULSE: u8 = 0x02;
    pub const ARM: u8 = 0x03;
    pub const DISARM: u8 = 0x04;
    pub const FIRE: u8 = 0x05;
    pub const SET_TRIGGER: u8 = 0x06;
    pub const START_STREAM: u8 = 0x07;
    pub const STOP_STREAM: u8 = 0x08;
    pub const GET_STATUS: u8 = 0x09;
    pub const HEARTBEAT: u8 = 0x0A;
}

impl Request {
    pub fn kind(&self) -> u8 {
        match self {
            Request::Identify => kind::IDENTIFY,
            Request::SetPulse(_) => kind::SET_PULSE,
            Request::Arm => kind::ARM,
            Request::Disarm => kind::DISARM,
            Request::Fire => kind::FIRE,
            Request::SetTrigger(_) => kind::SET_TRIGGER,
            Request::StartStream { .. } => kind::START_STREAM,
            Request::StopStream => kind::STOP_STREAM,
            Request::GetStatus => kind::GET_STATUS,
            Request::Heartbeat => kind::HEARTBEAT,
        }
    }

    fn body_len_of(kind: u8) -> Option<usize> {
        Some(match kind {
            kind::SET_PULSE => 12,
            kind::SET_TRIGGER => 10,
            kind::START_STREAM => 3,
            kind::IDENTIFY
            | kind::ARM
            | kind::DISARM
            | kind::FIRE
            | kind::STOP_STREAM
            | kind::GET_STATUS
            | kind::HEARTBEAT => 0,
            _ => return None,
        })
    }

    fn write_body(&self, w: &mut Writer<'_>) {
        match self {
            Request::SetPulse(p) => {
                w.u32(p.width_ns);
                w.u32(p.period_ns);
                w.u32(p.count);
            }
            Request::SetTrigger(t) => {
                w.u8(t.mode as u8);
                w.u32(t.lead_ns);
                w.u32(t.width_ns);
                w.bool(t.active_high);
            }
            Request::StartStream { spad_map, rate_hz } => {
                w.u8(*spad_map);
                w.u16(*rate_hz);
            }
            _ => {}
        }
    }

    /// Encodes this request with `tag` into `out`; returns the bytes written (delimiter included).
    pub fn encode(&self, tag: u16, out: &mut [u8]) -> Result<usize, EncodeError> {
        let kind = self.kind();
        let len = Request::body_len_of(kind).unwrap_or(0);
        encode_frame(out, kind, tag, len, |w| self.write_body(w))
    }

    /// Decodes a request from the bytes of one frame (see [`crate::FrameReader`]): the tag and the
    /// request, or why not.
    pub fn decode(buf: &mut [u8]) -> Result<(u16, Request), DecodeError> {
        let frame = decode_frame(buf)?;
        Ok((frame.tag, Request::from_frame(&frame)?))
    }

    /// The request in a frame already checked by [`decode_frame`].
    pub fn from_frame(frame: &RawFrame<'_>) -> Result<Request, DecodeError> {
        let kind = frame.kind;
        let expected = Request::body_len_of(kind).ok_or(DecodeError::UnknownKind { kind })?;
        expect_len(kind, frame.body, expected)?;
        let mut r = Reader::new(frame.body);
        Ok(match kind {
            kind::IDENTIFY => Request::Identify,
            kind::SET_PULSE => Request::SetPulse(PulseConfig {
                width_ns: r.u32(),
                period_ns: r.u32(),
                count: r.u32(),
            }),
            kind::ARM => Request::Arm,
            kind::DISARM => Request::Disarm,
            kind::FIRE => Request::Fire,
            kind::SET_TRIGGER => Request::SetTrigger(TriggerConfig {
                mode: TriggerMode::from_u8(r.u8())?,
                lead_ns: r.u32(),
                width_ns: r.u32(),
                active_high: r.bool("trigger.active_high")?,
            }),
            kind::START_STREAM => Request::StartStream {
                spad_map: r.u8(),
                rate_hz: r.u16(),
            },
            kind::STOP_STREAM => Request::StopStream,
            kind::GET_STATUS => Request::GetStatus,
            _ => Request::Heartbeat,
        })
    }
}
