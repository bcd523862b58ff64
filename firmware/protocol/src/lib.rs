//! The framed binary protocol between tprf (host) and its pulser / sensor-bridge firmware.
//!
//! One message is one frame on the serial line: the payload `version, kind, tag (u16 LE), body,
//! CRC-16 (LE)` COBS-encoded and closed by a zero byte, so a reader that starts mid-stream or loses
//! bytes resynchronises at the next zero. Every body has a fixed length per kind, so a truncated or
//! padded frame is refused by length even in the 1 in 65 536 case where its CRC happens to match.
//! Encoding writes into caller buffers ([`MAX_FRAME_LEN`] bytes always suffice); nothing allocates.
#![no_std]

#[cfg(feature = "std")]
extern crate std;

mod error;
mod frame;
mod histogram;
mod reader;
mod request;
mod response;
mod wire;

pub use error::{DecodeError, EncodeError, ErrorCode};
pub use frame::{FRAME_OVERHEAD, RawFrame, decode_frame};
pub use histogram::{BINS, CHANNELS, HistogramFrame};
pub use reader::{FrameReader, FrameTooLong};
pub use request::{PulseConfig, Request, TriggerConfig, TriggerMode};
pub use response::{BoardKind, Capabilities, Identity, Response, SafetyLimits, Status};

/// The protocol version carried in every frame; a decoder refuses any other.
pub const PROTOCOL_VERSION: u8 = 1;

/// The longest payload (before COBS): a histogram frame.
pub const MAX_PAYLOAD_LEN: usize = FRAME_OVERHEAD + histogram::BODY_LEN;

/// A buffer this long holds any encoded frame, its COBS overhead and the closing zero included.
pub const MAX_FRAME_LEN: usize = cobs::max_encoding_length(MAX_PAYLOAD_LEN) + 1;
