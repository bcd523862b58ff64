//! Responses, firmware to host: identity (with the safety limits the firmware enforces),
//! acknowledgement, refusal with an error code, status, and histogram frames.

use crate::error::{DecodeError, EncodeError, ErrorCode};
use crate::frame::{RawFrame, decode_frame, encode_frame};
use crate::histogram::{self, HistogramFrame};
use crate::wire::{Reader, Writer, expect_len};

/// Which firmware build answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum BoardKind {
    /// The firmware core running on the host against simulated hardware.
    Simulated = 0,
    /// Raspberry Pi Pico (RP2040).
    Rp2040Pico = 1,
}

/// What the board has: bit 0 a pulser, bit 1 a TMF882x sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capabilities(pub u8);

impl Capabilities {
    pub const PULSER: u8 = 1;
    pub const SENSOR: u8 = 2;

    pub fn pulser(self) -> bool {
        self.0 & Self::PULSER != 0
    }

    pub fn sensor(self) -> bool {
        self.0 & Self::SENSOR != 0
    }
}

/// The limits the firmware enforces whatever the host asks (reported so a host can plan within
/// them, never trusted from the host).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SafetyLimits {
    /// Maximum width / period, in parts per million.
    pub max_duty_ppm: u32,
    /// Maximum pulse rate (1 / period), in hertz.
    pub max_rate_hz: u32,
    pub min_width_ns: u32,
    pub max_width_ns: u32,
    /// Longest burst.
    pub max_count: u32,
    /// Armed, no request for this long: the firmware disarms itself.
    pub heartbeat_timeout_ms: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    pub protocol_version: u8,
    pub firmware_version: [u8; 3],
    pub board: BoardKind,
    pub capabilities: Capabilities,
    pub serial: u64,
    pub limits: SafetyLimits,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Status {
    pub armed: bool,
    pub interlock_closed: bool,
    /// A burst is running.
    pub firing: bool,
    pub streaming: bool,
    pub pulses_fired: u64,
    /// Histogram frames assembled (the next frame's sequence number).
    pub frames_produced: u32,
    /// Frames dropped because the host did not drain them in time.
    pub frames_dropped: u32,
    /// The last refusal or fault, if any since start.
    pub last_error: Option<ErrorCode>,
    pub uptime_ms: u64,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Response {
    Identity(Identity),
    /// The request of kind `of` was carried out.
    Ack {
        of: u8,
    },
    /// The request of kind `of` was refused, for `code`.
    Refused {
        of: u8,
        code: ErrorCode,
    },
    Status(Status),
    Histogram(HistogramFrame),
}

pub(crate) mod kind {
    pub const IDENTITY: u8 = 0x81;
    pub const ACK: u8 = 0x82;
    pub const REFUSED: u8 = 0x83;
    pub const STATUS: u8 = 0x84;
    pub const HISTOGRAM: u8 = 0x85;
}

const IDENTITY_LEN: usize = 1 + 3 + 1 + 1 + 8 + 6 * 4;
const STATUS_LEN: usize = 4 + 8 + 4 + 4 + 1 + 8;

impl Response {
    pub fn kind(&self) -> u8 {
        match self {
            Response::Identity(_) => kind::IDENTITY,
            Response::Ack { .. } => kind::ACK,
            Response::Refused { .. } => kind::REFUSED,
            Response::Status(_) => kind::STATUS,
            Response::Histogram(_) => kind::HISTOGRAM,
        }
    }

    /// Encodes this response with `tag` (the request's) into `out`; returns the bytes written.
    /// A histogram frame is always sent with tag 0.
    pub fn encode(&self, tag: u16, out: &mut [u8]) -> Result<usize, EncodeError> {
        match self {
            Response::Identity(id) => encode_frame(out, kind::IDENTITY, tag, IDENTITY_LEN, |w| {
                write_identity(w, id)
            }),
            Response::Ack { of } => encode_frame(out, kind::ACK, tag, 1, |w| w.u8(*of)),
            Response::Refused { of, code } => encode_frame(out, kind::REFUSED, tag, 2, |w| {
                w.u8(*of);
                w.u8(*code as u8);
            }),
            Response::Status(s) => {
                encode_frame(out, kind::STATUS, tag, STATUS_LEN, |w| write_status(w, s))
            }
            Response::Histogram(h) => h.encode(out),
        }
    }

    /// Decodes a response from the bytes of one frame: the tag and the response, or why not.
    pub fn decode(buf: &mut [u8]) -> Result<(u16, Response), DecodeError> {
        let frame = decode_frame(buf)?;
        Ok((frame.tag, Response::from_frame(&frame)?))
    }

    /// The response in a frame already checked by [`decode_frame`].
    pub fn from_frame(frame: &RawFrame<'_>) -> Result<Response, DecodeError> {
        let k = frame.kind;
        let body = frame.body;
        let mut r = Reader::new(body);
        match k {
            kind::IDENTITY => {
                expect_len(k, body, IDENTITY_LEN)?;
                Ok(Response::Identity(read_identity(&mut r)?))
            }
            kind::ACK => {
                expect_len(k, body, 1)?;
                Ok(Response::Ack { of: r.u8() })
            }
            kind::REFUSED => {
                expect_len(k, body, 2)?;
                let of = r.u8();
                let code = r.u8();
                let code = ErrorCode::from_u8(code).ok_or(DecodeError::BadField {
                    field: "refused.code",
                    value: code as u32,
                })?;
                Ok(Response::Refused { of, code })
            }
            kind::STATUS => {
                expect_len(k, body, STATUS_LEN)?;
                Ok(Response::Status(read_status(&mut r)?))
            }
            kind::HISTOGRAM => {
                expect_len(k, body, histogram::BODY_LEN)?;
                let mut h = HistogramFrame::zeroed();
                h.read_from(frame)?;
                Ok(Response::Histogram(h))
            }
            _ => Err(DecodeError::UnknownKind { kind: k }),
        }
    }
}

fn write_identity(w: &mut Writer<'_>, id: &Identity) {
    w.u8(id.protocol_version);
    w.bytes(&id.firmware_version);
    w.u8(id.board as u8);
    w.u8(id.capabilities.0);
    w.u64(id.serial);
    let l = &id.limits;
    for v in [
        l.max_duty_ppm,
        l.max_rate_hz,
        l.min_width_ns,
        l.max_width_ns,
        l.max_count,
        l.heartbeat_timeout_ms,
    ] {
        w.u32(v);
    }
}

fn read_identity(r: &mut Reader<'_>) -> Result<Identity, DecodeError> {
    let protocol_version = r.u8();
    let firmware_version = [r.u8(), r.u8(), r.u8()];
    let board = match r.u8() {
        0 => BoardKind::Simulated,
        1 => BoardKind::Rp2040Pico,
        v => {
            return Err(DecodeError::BadField {
                field: "identity.board",
                value: v as u32,
            });
        }
    };
    let capabilities = Capabilities(r.u8());
    let serial = r.u64();
    let limits = SafetyLimits {
        max_duty_ppm: r.u32(),
        max_rate_hz: r.u32(),
        min_width_ns: r.u32(),
        max_width_ns: r.u32(),
        max_count: r.u32(),
        heartbeat_timeout_ms: r.u32(),
    };
    Ok(Identity {
        protocol_version,
        firmware_version,
        board,
        capabilities,
        serial,
        limits,
    })
}

fn write_status(w: &mut Writer<'_>, s: &Status) {
    w.bool(s.armed);
    w.bool(s.interlock_closed);
    w.bool(s.firing);
    w.bool(s.streaming);
    w.u64(s.pulses_fired);
    w.u32(s.frames_produced);
    w.u32(s.frames_dropped);
    w.u8(s.last_error.map_or(0, |c| c as u8));
    w.u64(s.uptime_ms);
}

fn read_status(r: &mut Reader<'_>) -> Result<Status, DecodeError> {
    let armed = r.bool("status.armed")?;
    let interlock_closed = r.bool("status.interlock_closed")?;
    let firing = r.bool("status.firing")?;
    let streaming = r.bool("status.streaming")?;
    let pulses_fired = r.u64();
    let frames_produced = r.u32();
    let frames_dropped = r.u32();
    let last = r.u8();
    let last_error = match last {
        0 => None,
        v => Some(ErrorCode::from_u8(v).ok_or(DecodeError::BadField {
            field: "status.last_error",
            value: v as u32,
        })?),
    };
    let uptime_ms = r.u64();
    Ok(Status {
        armed,
        interlock_closed,
        firing,
        streaming,
        pulses_fired,
        frames_produced,
        frames_dropped,
        last_error,
        uptime_ms,
    })
}
