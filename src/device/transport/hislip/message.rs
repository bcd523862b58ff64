//! HiSLIP messages (IVI-6.1, High-Speed LAN Instrument Protocol): the 16-byte header every
//! message on either channel starts with, the message types and codes, and taking one whole
//! message off the front of a byte stream. Pure: no I/O, every length bounded before it is
//! trusted.
//!
//! Header layout (big-endian): the prologue `HS`, the message type (one byte), the control
//! code (one byte), the message parameter (four bytes), the payload length (eight bytes).

/// The port HiSLIP servers listen on (IANA "hislip").
pub const HISLIP_PORT: u16 = 4880;
pub const HEADER_LEN: usize = 16;
const PROLOGUE: [u8; 2] = *b"HS";
/// Protocol version 1.0, as (major << 8) | minor in the upper half of Initialize's parameter.
/// Version 1.0's features (no encryption, no credit-based flow) are all this speaks.
pub const PROTOCOL_VERSION_1_0: u16 = 0x0100;
/// The message id a client's first Data, DataEND or Trigger carries, and the one it starts
/// from again after a device clear; each such message adds 2.
pub const FIRST_MESSAGE_ID: u32 = 0xFFFF_FF00;
/// A server's Data with this message id answers no particular client message.
pub const ANY_MESSAGE_ID: u32 = 0xFFFF_FFFF;
/// The two-character vendor id this side puts in Initialize and AsyncInitializeResponse
/// ("TP" for tprf; IVI-6.1 asks only that it be two ASCII characters).
pub const VENDOR_ID: [u8; 2] = *b"TP";

/// The message types (IVI-6.1 table of message types; 128 to 255 are vendor-defined).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MessageType {
    Initialize,
    InitializeResponse,
    FatalError,
    Error,
    AsyncLock,
    AsyncLockResponse,
    Data,
    DataEnd,
    DeviceClearComplete,
    DeviceClearAcknowledge,
    AsyncRemoteLocalControl,
    AsyncRemoteLocalResponse,
    Trigger,
    Interrupted,
    AsyncInterrupted,
    AsyncMaximumMessageSize,
    AsyncMaximumMessageSizeResponse,
    AsyncInitialize,
    AsyncInitializeResponse,
    AsyncDeviceClear,
    AsyncServiceRequest,
    AsyncStatusQuery,
    AsyncStatusResponse,
    AsyncDeviceClearAcknowledge,
    AsyncLockInfo,
    AsyncLockInfoResponse,
    /// A type this does not know (later versions' encryption and authentication messages,
    /// reserved values, vendor-defined ones), kept so it can be answered with an Error.
    Other(u8),
}

impl MessageType {
    pub fn code(self) -> u8 {
        use MessageType::*;
        match self {
            Initialize => 0,
            InitializeResponse => 1,
            FatalError => 2,
            Error => 3,
            AsyncLock => 4,
            AsyncLockResponse => 5,
            Data => 6,
            DataEnd => 7,
            DeviceClearComplete => 8,
            DeviceClearAcknowledge => 9,
            AsyncRemoteLocalControl => 10,
            AsyncRemoteLocalResponse => 11,
            Trigger => 12,
            Interrupted => 13,
            AsyncInterrupted => 14,
            AsyncMaximumMessageSize => 15,
            AsyncMaximumMessageSizeResponse => 16,
            AsyncInitialize => 17,
            AsyncInitializeResponse => 18,
            AsyncDeviceClear => 19,
            AsyncServiceRequest => 20,
            AsyncStatusQuery => 21,
            AsyncStatusResponse => 22,
            AsyncDeviceClearAcknowledge => 23,
            AsyncLockInfo => 24,
            AsyncLockInfoResponse => 25,
            Other(code) => code,
        }
    }

    pub fn from_code(code: u8) -> MessageType {
        use MessageType::*;
        const KNOWN: [MessageType; 26] = [
            Initialize,
            InitializeResponse,
            FatalError,
            Error,
            AsyncLock,
            AsyncLockResponse,
            Data,
            DataEnd,
            DeviceClearComplete,
            DeviceClearAcknowledge,
            AsyncRemoteLocalControl,
            AsyncRemoteLocalResponse,
            Trigger,
            Interrupted,
            AsyncInterrupted,
            AsyncMaximumMessageSize,
            AsyncMaximumMessageSizeResponse,
            AsyncInitialize,
            AsyncInitializeResponse,
            AsyncDeviceClear,
            AsyncServiceRequest,
            AsyncStatusQuery,
            AsyncStatusResponse,
            AsyncDeviceClearAcknowledge,
            AsyncLockInfo,
            AsyncLockInfoResponse,
        ];
        KNOWN.get(usize::from(code)).copied().unwrap_or(Other(code))
    }
}

/// FatalError control codes (after one, the sender closes both channels).
pub mod fatal {
    pub const UNIDENTIFIED: u8 = 0;
    pub const POORLY_FORMED_HEADER: u8 = 1;
    pub const CHANNELS_NOT_ESTABLISHED: u8 = 2;
    pub const INVALID_INITIALIZATION: u8 = 3;
    pub const TOO_MANY_CLIENTS: u8 = 4;
}

/// Error control codes (the connection goes on).
pub mod error {
    pub const UNIDENTIFIED: u8 = 0;
    pub const UNRECOGNIZED_MESSAGE_TYPE: u8 = 1;
    pub const UNRECOGNIZED_CONTROL_CODE: u8 = 2;
    pub const UNRECOGNIZED_VENDOR_MESSAGE: u8 = 3;
    pub const MESSAGE_TOO_LARGE: u8 = 4;
}

/// AsyncLock control codes from the client, and AsyncLockResponse codes from the server.
pub mod lock {
    pub const RELEASE: u8 = 0;
    pub const REQUEST: u8 = 1;
    pub const FAILURE: u8 = 0;
    pub const SUCCESS: u8 = 1;
    /// A shared lock released (answer to a release; a release of the exclusive lock is
    /// answered SUCCESS).
    pub const SUCCESS_SHARED: u8 = 2;
    /// An invalid request: releasing a lock not held.
    pub const ERROR: u8 = 3;
}

/// What a FatalError or Error code means, for messages.
pub fn describe(kind: MessageType, code: u8) -> &'static str {
    match (kind, code) {
        (MessageType::FatalError, fatal::UNIDENTIFIED) => "unidentified error",
        (MessageType::FatalError, fatal::POORLY_FORMED_HEADER) => "poorly formed message header",
        (MessageType::FatalError, fatal::CHANNELS_NOT_ESTABLISHED) => {
            "attempt to use the connection without both channels established"
        }
        (MessageType::FatalError, fatal::INVALID_INITIALIZATION) => {
            "invalid initialization sequence"
        }
        (MessageType::FatalError, fatal::TOO_MANY_CLIENTS) => {
            "the server refused the connection: too many clients"
        }
        (MessageType::Error, error::UNIDENTIFIED) => "unidentified error",
        (MessageType::Error, error::UNRECOGNIZED_MESSAGE_TYPE) => "unrecognized message type",
        (MessageType::Error, error::UNRECOGNIZED_CONTROL_CODE) => "unrecognized control code",
        (MessageType::Error, error::UNRECOGNIZED_VENDOR_MESSAGE) => {
            "unrecognized vendor-defined message"
        }
        (MessageType::Error, error::MESSAGE_TOO_LARGE) => "message too large",
        _ => "a code this side does not know",
    }
}

/// One message header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub kind: MessageType,
    pub control: u8,
    pub parameter: u32,
    pub payload_len: u64,
}

/// Why bytes are not a HiSLIP message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HislipError {
    #[error("the message does not start with the prologue \"HS\" (found {0:02x?})")]
    BadPrologue([u8; 2]),
    #[error("a {kind:?} message of {claimed} payload bytes, more than the {limit} allowed")]
    TooLarge {
        kind: MessageType,
        claimed: u64,
        limit: u64,
    },
}

impl Header {
    pub fn new(kind: MessageType, control: u8, parameter: u32, payload_len: u64) -> Header {
        Header {
            kind,
            control,
            parameter,
            payload_len,
        }
    }

    pub fn encode(&self) -> [u8; HEADER_LEN] {
        let mut out = [0u8; HEADER_LEN];
        out[..2].copy_from_slice(&PROLOGUE);
        out[2] = self.kind.code();
        out[3] = self.control;
        out[4..8].copy_from_slice(&self.parameter.to_be_bytes());
        out[8..].copy_from_slice(&self.payload_len.to_be_bytes());
        out
    }

    /// The header at the start of `bytes`; `Ok(None)` while fewer than 16 bytes are there.
    pub fn decode(bytes: &[u8]) -> Result<Option<Header>, HislipError> {
        if bytes.len() >= 2 && bytes[..2] != PROLOGUE {
            return Err(HislipError::BadPrologue([bytes[0], bytes[1]]));
        }
        let Some(b) = bytes.get(..HEADER_LEN) else {
            return Ok(None);
        };
        Ok(Some(Header {
            kind: MessageType::from_code(b[2]),
            control: b[3],
            parameter: u32::from_be_bytes([b[4], b[5], b[6], b[7]]),
            payload_len: u64::from_be_bytes([b[8], b[9], b[10], b[11], b[12], b[13], b[14], b[15]]),
        }))
    }

    /// The upper 16 bits of the parameter (Initialize: the client's protocol version;
    /// InitializeResponse: the server's) and the lower 16 (the vendor id, or the session id).
    pub fn parameter_halves(&self) -> (u16, u16) {
        ((self.parameter >> 16) as u16, self.parameter as u16)
    }
}

/// A message taken off a stream: its header, its payload, and how many bytes it took.
pub type Taken<'a> = (Header, &'a [u8], usize);

/// The whole message at the start of `stream`; `None` while more is needed. A payload above
/// `max_payload` is an error as soon as the header is there.
pub fn take_message(stream: &[u8], max_payload: u64) -> Result<Option<Taken<'_>>, HislipError> {
    let Some(header) = Header::decode(stream)? else {
        return Ok(None);
    };
    if header.payload_len > max_payload {
        return Err(HislipError::TooLarge {
            kind: header.kind,
            claimed: header.payload_len,
            limit: max_payload,
        });
    }
    let end = HEADER_LEN + header.payload_len as usize;
    match stream.get(HEADER_LEN..end) {
        Some(payload) => Ok(Some((header, payload, end))),
        None => Ok(None),
    }
}

/// A header and its payload, ready to send.
pub fn encode_message(kind: MessageType, control: u8, parameter: u32, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(&Header::new(kind, control, parameter, payload.len() as u64).encode());
    out.extend_from_slice(payload);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn initialize_has_the_ivi_layout() {
        let parameter =
            (u32::from(PROTOCOL_VERSION_1_0) << 16) | u32::from(u16::from_be_bytes(VENDOR_ID));
        let bytes = encode_message(MessageType::Initialize, 0, parameter, b"hislip0");
        assert_eq!(&bytes[..8], b"HS\x00\x00\x01\x00TP");
        assert_eq!(&bytes[8..16], &7u64.to_be_bytes());
        let (header, payload, used) = take_message(&bytes, 64).unwrap().unwrap();
        assert_eq!(
            header.parameter_halves(),
            (0x0100, u16::from_be_bytes(*b"TP"))
        );
        assert_eq!((payload, used), (&b"hislip0"[..], 23));
    }

    #[test]
    fn a_large_claim_is_refused_before_its_payload_and_a_bad_prologue_at_once() {
        let header = Header::new(MessageType::Data, 0, 1, u64::MAX).encode();
        assert!(matches!(
            take_message(&header, 1 << 20),
            Err(HislipError::TooLarge {
                claimed: u64::MAX,
                ..
            })
        ));
        assert_eq!(Header::decode(b"XS"), Err(HislipError::BadPrologue(*b"XS")));
        assert_eq!(Header::decode(b"HS\x06"), Ok(None));
    }

    proptest! {
        #[test]
        fn messages_round_trip(kind in any::<u8>(), control in any::<u8>(), parameter in any::<u32>(),
                               payload in proptest::collection::vec(any::<u8>(), 0..64)) {
            let bytes = encode_message(MessageType::from_code(kind), control, parameter, &payload);
            let (header, body, used) = take_message(&bytes, 64).unwrap().unwrap();
            prop_assert_eq!(header.kind.code(), kind);
            prop_assert_eq!(MessageType::from_code(kind), header.kind);
            prop_assert_eq!((header.control, header.parameter), (control, parameter));
            prop_assert_eq!(body, &payload[..]);
            prop_assert_eq!(used, bytes.len());
            prop_assert_eq!(take_message(&bytes[..used - 1], 64), Ok(None));
        }

        #[test]
        fn any_bytes_decode_or_fail_without_panic(bytes in proptest::collection::vec(any::<u8>(), 0..48)) {
            if let Ok(Some((header, payload, used))) = take_message(&bytes, 32) {
                prop_assert_eq!(used, HEADER_LEN + payload.len());
                prop_assert_eq!(Header::decode(&header.encode()), Ok(Some(header)));
            }
        }
    }
}
