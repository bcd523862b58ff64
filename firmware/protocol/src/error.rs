//! Errors: why a frame could not be decoded or encoded, and the refusal codes the firmware sends.

use core::fmt;

/// Why bytes from the line are not a valid frame. Every malformed input maps to one of these;
/// the decoder never panics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// No bytes between two delimiters.
    Empty,
    /// The bytes are not valid COBS (a length code points past the end of the frame).
    Cobs,
    /// Fewer bytes than a header and a CRC.
    TooShort { len: usize },
    /// The CRC-16 over the payload does not match the one received: a corrupted frame.
    Crc { computed: u16, received: u16 },
    /// A well-formed frame of another protocol version.
    Version { found: u8 },
    /// A kind byte this side does not know (or a response where a request was expected).
    UnknownKind { kind: u8 },
    /// The body length does not match the fixed length of the kind.
    WrongLength {
        kind: u8,
        expected: usize,
        found: usize,
    },
    /// A field holds a value outside its enumeration.
    BadField { field: &'static str, value: u32 },
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::Empty => write!(f, "empty frame"),
            DecodeError::Cobs => write!(f, "invalid COBS encoding"),
            DecodeError::TooShort { len } => {
                write!(f, "frame of {len} bytes is shorter than header and CRC")
            }
            DecodeError::Crc { computed, received } => write!(
                f,
                "CRC mismatch: computed 0x{computed:04x}, frame says 0x{received:04x}"
            ),
            DecodeError::Version { found } => write!(
                f,
                "protocol version {found}, this side speaks {}",
                crate::PROTOCOL_VERSION
            ),
            DecodeError::UnknownKind { kind } => write!(f, "unknown message kind 0x{kind:02x}"),
            DecodeError::WrongLength {
                kind,
                expected,
                found,
            } => write!(
                f,
                "message kind 0x{kind:02x} has a {expected}-byte body, frame has {found}"
            ),
            DecodeError::BadField { field, value } => {
                write!(f, "field {field} has invalid value {value}")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for DecodeError {}

/// The caller's buffer cannot hold the encoded frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EncodeError {
    pub needed: usize,
    pub available: usize,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "encode buffer of {} bytes, frame needs up to {}",
            self.available, self.needed
        )
    }
}

#[cfg(feature = "std")]
impl std::error::Error for EncodeError {}

/// Why the firmware refused a request (sent back in `Response::Refused`, and kept as the last
/// error in `Status`). The numeric values are part of the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum ErrorCode {
    /// Fire while disarmed.
    NotArmed = 1,
    /// The interlock is open: arming and firing are refused, an armed pulser was disarmed.
    InterlockOpen = 2,
    /// width / period above the firmware's maximum duty cycle.
    DutyCycleTooHigh = 3,
    /// 1 / period above the firmware's maximum pulse rate.
    RateTooHigh = 4,
    /// Pulse width zero, below the minimum or above the maximum the board can make.
    PulseWidthOutOfRange = 5,
    /// Pulse count zero or above the maximum burst length.
    PulseCountOutOfRange = 6,
    /// Fire before any pulse configuration was accepted.
    NoPulseConfigured = 7,
    /// A burst is still running (set pulse / fire during a burst).
    Busy = 8,
    /// No request within the heartbeat timeout while armed: the firmware disarmed itself.
    WatchdogExpired = 9,
    /// Streaming asked of a board without a sensor.
    SensorAbsent = 10,
    /// The sensor did not answer as its driver expects.
    SensorFault = 11,
    /// A SPAD map this firmware does not stream (see firmware/README.md).
    UnsupportedSpadMap = 12,
    /// Histogram rate zero or above the sensor's maximum.
    StreamRateOutOfRange = 13,
    /// A frame from the host failed COBS, CRC or length checks.
    BadFrame = 14,
    /// A frame of another protocol version.
    UnsupportedVersion = 15,
    /// A kind byte the firmware does not know.
    UnknownRequest = 16,
    /// Trigger lead or width outside what the board can make.
    TriggerOutOfRange = 17,
}

impl ErrorCode {
    /// Every code, in numeric order (for tests and host-side tables).
    pub const ALL: [ErrorCode; 17] = [
        ErrorCode::NotArmed,
        ErrorCode::InterlockOpen,
        ErrorCode::DutyCycleTooHigh,
        ErrorCode::RateTooHigh,
        ErrorCode::PulseWidthOutOfRange,
        ErrorCode::PulseCountOutOfRange,
        ErrorCode::NoPulseConfigured,
        ErrorCode::Busy,
        ErrorCode::WatchdogExpired,
        ErrorCode::SensorAbsent,
        ErrorCode::SensorFault,
        ErrorCode::UnsupportedSpadMap,
        ErrorCode::StreamRateOutOfRange,
        ErrorCode::BadFrame,
        ErrorCode::UnsupportedVersion,
        ErrorCode::UnknownRequest,
        ErrorCode::TriggerOutOfRange,
    ];

    pub fn from_u8(value: u8) -> Option<ErrorCode> {
        ErrorCode::ALL.iter().copied().find(|c| *c as u8 == value)
    }

    /// A short English description for logs and host error messages.
    pub fn describe(self) -> &'static str {
        match self {
            ErrorCode::NotArmed => "not armed",
            ErrorCode::InterlockOpen => "interlock open",
            ErrorCode::DutyCycleTooHigh => "duty cycle above the firmware limit",
            ErrorCode::RateTooHigh => "pulse rate above the firmware limit",
            ErrorCode::PulseWidthOutOfRange => "pulse width out of range",
            ErrorCode::PulseCountOutOfRange => "pulse count out of range",
            ErrorCode::NoPulseConfigured => "no pulse configured",
            ErrorCode::Busy => "a burst is running",
            ErrorCode::WatchdogExpired => "host heartbeat timed out, disarmed",
            ErrorCode::SensorAbsent => "no sensor on this board",
            ErrorCode::SensorFault => "sensor fault",
            ErrorCode::UnsupportedSpadMap => "unsupported SPAD map",
            ErrorCode::StreamRateOutOfRange => "histogram rate out of range",
            ErrorCode::BadFrame => "bad frame (COBS, CRC or length)",
            ErrorCode::UnsupportedVersion => "unsupported protocol version",
            ErrorCode::UnknownRequest => "unknown request",
            ErrorCode::TriggerOutOfRange => "trigger lead or width out of range",
        }
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (code {})", self.describe(), *self as u8)
    }
}
