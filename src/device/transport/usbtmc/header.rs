//! The 12-byte USBTMC bulk header: encoding, decoding and the checks a host makes on a reply.
//!
//! Layout (USBTMC 1.0, table 1): byte 0 MsgID, 1 bTag, 2 ~bTag, 3 reserved, 4..8 TransferSize
//! (u32 little endian, payload bytes only), 8 bmTransferAttributes, 9 TermChar (in a
//! REQUEST_DEV_DEP_MSG_IN), 10..12 reserved. Pure functions with no I/O, so the decoder can be
//! fuzzed and fed arbitrary bytes by proptests. Reserved bytes are written as zero and not
//! checked on decoding: real instruments are known to leave junk there, and nothing depends on it.

use std::fmt;

/// Bytes in every bulk header.
pub const HEADER_LEN: usize = 12;

/// Attribute bit 0 of DEV_DEP_MSG_OUT and DEV_DEP_MSG_IN: this transfer ends the message.
pub const ATTR_EOM: u8 = 0x01;
/// Attribute bit 1: in a REQUEST_DEV_DEP_MSG_IN, "stop at TermChar"; in the DEV_DEP_MSG_IN
/// reply, "this transfer ended because TermChar was sent".
pub const ATTR_TERM_CHAR: u8 = 0x02;

/// The bulk message kinds tprf speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MsgId {
    /// Host to device: a command message (1).
    DevDepMsgOut,
    /// Host to device, a request for up to TransferSize reply bytes (2); the device's reply
    /// on bulk-IN carries the same MsgID.
    DevDepMsgIn,
    /// USB488 TRIGGER (128), the bulk form of a GPIB group execute trigger.
    Trigger,
}

impl MsgId {
    pub fn code(self) -> u8 {
        match self {
            MsgId::DevDepMsgOut => 1,
            MsgId::DevDepMsgIn => 2,
            MsgId::Trigger => 128,
        }
    }

    pub fn from_code(code: u8) -> Option<MsgId> {
        match code {
            1 => Some(MsgId::DevDepMsgOut),
            2 => Some(MsgId::DevDepMsgIn),
            128 => Some(MsgId::Trigger),
            _ => None,
        }
    }
}

impl fmt::Display for MsgId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            MsgId::DevDepMsgOut => "DEV_DEP_MSG_OUT",
            MsgId::DevDepMsgIn => "DEV_DEP_MSG_IN",
            MsgId::Trigger => "TRIGGER",
        };
        write!(f, "{name} ({})", self.code())
    }
}

/// A decoded bulk header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub msg_id: MsgId,
    /// 1..=255; 0 is never a valid tag.
    pub tag: u8,
    pub transfer_size: u32,
    pub attributes: u8,
    pub term_char: u8,
}

/// Why 12 bytes are not an acceptable header.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HeaderError {
    #[error("USBTMC header cut short: {got} of 12 bytes")]
    Short { got: usize },
    #[error("USBTMC header with unknown MsgID {0}")]
    UnknownMsgId(u8),
    #[error("USBTMC header with bTag 0, which no transfer may use")]
    ZeroTag,
    #[error("USBTMC header check failed: ~bTag is 0x{inverse:02X}, the complement of bTag 0x{tag:02X} is 0x{expected:02X}", expected = !tag)]
    TagCheck { tag: u8, inverse: u8 },
    #[error("USBTMC reply is {got}, expected {expected}")]
    WrongMsgId { expected: MsgId, got: MsgId },
    #[error(
        "USBTMC reply carries bTag {got} but the outstanding request is bTag {expected} (a stale or foreign reply)"
    )]
    WrongTag { expected: u8, got: u8 },
    #[error("USBTMC reply announces {transfer_size} bytes, more than the {requested} requested")]
    TooLong { transfer_size: u32, requested: u32 },
}

impl Header {
    /// A command message header carrying `payload_len` bytes.
    pub fn dev_dep_msg_out(tag: u8, payload_len: u32, end_of_message: bool) -> Header {
        Header {
            msg_id: MsgId::DevDepMsgOut,
            tag,
            transfer_size: payload_len,
            attributes: if end_of_message { ATTR_EOM } else { 0 },
            term_char: 0,
        }
    }

    /// A request for up to `max_len` reply bytes, optionally stopping at `term_char`.
    pub fn request_dev_dep_msg_in(tag: u8, max_len: u32, term_char: Option<u8>) -> Header {
        Header {
            msg_id: MsgId::DevDepMsgIn,
            tag,
            transfer_size: max_len,
            attributes: if term_char.is_some() {
                ATTR_TERM_CHAR
            } else {
                0
            },
            term_char: term_char.unwrap_or(0),
        }
    }

    /// The device's reply header for `payload_len` bytes.
    pub fn dev_dep_msg_in(tag: u8, payload_len: u32, end_of_message: bool) -> Header {
        Header {
            msg_id: MsgId::DevDepMsgIn,
            ..Header::dev_dep_msg_out(tag, payload_len, end_of_message)
        }
    }

    /// A USB488 TRIGGER message (no payload).
    pub fn trigger(tag: u8) -> Header {
        Header {
            msg_id: MsgId::Trigger,
            tag,
            transfer_size: 0,
            attributes: 0,
            term_char: 0,
        }
    }

    pub fn end_of_message(&self) -> bool {
        self.attributes & ATTR_EOM != 0
    }

    pub fn encode(&self) -> [u8; HEADER_LEN] {
        let mut bytes = [0u8; HEADER_LEN];
        bytes[0] = self.msg_id.code();
        bytes[1] = self.tag;
        bytes[2] = !self.tag;
        if self.msg_id != MsgId::Trigger {
            bytes[4..8].copy_from_slice(&self.transfer_size.to_le_bytes());
            bytes[8] = self.attributes;
        }
        if self.msg_id == MsgId::DevDepMsgIn {
            bytes[9] = self.term_char;
        }
        bytes
    }

    /// Decode the first 12 bytes of `bytes`, checking what any header must satisfy: a known
    /// MsgID, a non-zero bTag and its complement. Bytes past the header are ignored.
    pub fn decode(bytes: &[u8]) -> Result<Header, HeaderError> {
        let Some(bytes) = bytes.get(..HEADER_LEN) else {
            return Err(HeaderError::Short { got: bytes.len() });
        };
        let msg_id = MsgId::from_code(bytes[0]).ok_or(HeaderError::UnknownMsgId(bytes[0]))?;
        let tag = bytes[1];
        if tag == 0 {
            return Err(HeaderError::ZeroTag);
        }
        if bytes[2] != !tag {
            return Err(HeaderError::TagCheck {
                tag,
                inverse: bytes[2],
            });
        }
        let transfer_size = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
        Ok(match msg_id {
            MsgId::Trigger => Header::trigger(tag),
            MsgId::DevDepMsgOut => Header {
                msg_id,
                tag,
                transfer_size,
                attributes: bytes[8],
                term_char: 0,
            },
            MsgId::DevDepMsgIn => Header {
                msg_id,
                tag,
                transfer_size,
                attributes: bytes[8],
                term_char: bytes[9],
            },
        })
    }

    /// Decode a device's DEV_DEP_MSG_IN reply and check it answers the outstanding request
    /// (bTag `expected_tag`, at most `requested` bytes).
    pub fn decode_reply(
        bytes: &[u8],
        expected_tag: u8,
        requested: u32,
    ) -> Result<Header, HeaderError> {
        let header = Header::decode(bytes)?;
        if header.msg_id != MsgId::DevDepMsgIn {
            return Err(HeaderError::WrongMsgId {
                expected: MsgId::DevDepMsgIn,
                got: header.msg_id,
            });
        }
        if header.tag != expected_tag {
            return Err(HeaderError::WrongTag {
                expected: expected_tag,
                got: header.tag,
            });
        }
        if header.transfer_size > requested {
            return Err(HeaderError::TooLong {
                transfer_size: header.transfer_size,
                requested,
            });
        }
        Ok(header)
    }
}

/// Zero bytes that follow `len` bytes so the total is a multiple of 4, as every bulk-OUT
/// transfer must be.
pub fn padding_len(len: usize) -> usize {
    (4 - len % 4) % 4
}

/// A complete bulk-OUT transfer: header, payload, zero padding to a multiple of 4.
pub fn frame_out(header: &Header, payload: &[u8]) -> Vec<u8> {
    let mut frame = Vec::with_capacity(HEADER_LEN + payload.len() + 3);
    frame.extend_from_slice(&header.encode());
    frame.extend_from_slice(payload);
    frame.resize(frame.len() + padding_len(frame.len()), 0);
    frame
}

/// The bTag sequence of one connection: 1, 2, ..., 255, 1, ... (0 is skipped on wrap).
#[derive(Debug, Clone, Default)]
pub struct TagSequence {
    last: u8,
}

impl TagSequence {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn next_tag(&mut self) -> u8 {
        self.last = if self.last == u8::MAX {
            1
        } else {
            self.last + 1
        };
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn out_header_bytes_match_the_layout() {
        let header = Header::dev_dep_msg_out(0x2A, 6, true);
        assert_eq!(
            header.encode(),
            [1, 0x2A, 0xD5, 0, 6, 0, 0, 0, ATTR_EOM, 0, 0, 0]
        );
        let frame = frame_out(&header, b"*IDN?\n");
        assert_eq!(frame.len(), 20);
        assert_eq!(&frame[12..18], b"*IDN?\n");
        assert_eq!(&frame[18..], [0, 0]);
        // Aligned payload: no padding.
        assert_eq!(
            frame_out(&Header::dev_dep_msg_out(1, 4, true), b"ABCD").len(),
            16
        );
    }

    #[test]
    fn request_header_carries_size_and_term_char() {
        let header = Header::request_dev_dep_msg_in(255, 0x0010_0000, Some(b'\n'));
        assert_eq!(
            header.encode(),
            [
                2,
                255,
                0,
                0,
                0x00,
                0x00,
                0x10,
                0x00,
                ATTR_TERM_CHAR,
                b'\n',
                0,
                0
            ]
        );
        let plain = Header::request_dev_dep_msg_in(7, 64, None).encode();
        assert_eq!(plain[8], 0);
        assert_eq!(plain[9], 0);
        assert_eq!(
            Header::trigger(3).encode(),
            [128, 3, 0xFC, 0, 0, 0, 0, 0, 0, 0, 0, 0]
        );
    }

    #[test]
    fn tags_run_1_to_255_and_skip_zero() {
        let mut tags = TagSequence::new();
        let first: Vec<u8> = (0..255).map(|_| tags.next_tag()).collect();
        assert_eq!(first, (1..=255).collect::<Vec<u8>>());
        assert_eq!(tags.next_tag(), 1);
        assert_eq!(tags.next_tag(), 2);
    }

    #[test]
    fn reply_checks() {
        let reply = Header::dev_dep_msg_in(9, 100, true).encode();
        let header = Header::decode_reply(&reply, 9, 100).unwrap();
        assert!(header.end_of_message());
        assert_eq!(header.transfer_size, 100);
        assert_eq!(
            Header::decode_reply(&reply, 8, 100),
            Err(HeaderError::WrongTag {
                expected: 8,
                got: 9
            })
        );
        assert_eq!(
            Header::decode_reply(&reply, 9, 99),
            Err(HeaderError::TooLong {
                transfer_size: 100,
                requested: 99
            })
        );
        let out = Header::dev_dep_msg_out(9, 1, true).encode();
        assert_eq!(
            Header::decode_reply(&out, 9, 100),
            Err(HeaderError::WrongMsgId {
                expected: MsgId::DevDepMsgIn,
                got: MsgId::DevDepMsgOut
            })
        );
        let mut bad_inverse = reply;
        bad_inverse[2] = 0x00;
        let err = Header::decode_reply(&bad_inverse, 9, 100).unwrap_err();
        assert_eq!(err, HeaderError::TagCheck { tag: 9, inverse: 0 });
        assert!(
            err.to_string().contains("complement of bTag 0x09 is 0xF6"),
            "{err}"
        );
        let mut unknown = reply;
        unknown[0] = 127;
        assert_eq!(
            Header::decode(&unknown),
            Err(HeaderError::UnknownMsgId(127))
        );
        let mut zero = reply;
        zero[1] = 0;
        zero[2] = 0xFF;
        assert_eq!(Header::decode(&zero), Err(HeaderError::ZeroTag));
        assert_eq!(
            Header::decode(&reply[..11]),
            Err(HeaderError::Short { got: 11 })
        );
    }

    fn arb_header() -> impl Strategy<Value = Header> {
        (
            prop_oneof![
                Just(MsgId::DevDepMsgOut),
                Just(MsgId::DevDepMsgIn),
                Just(MsgId::Trigger)
            ],
            1u8..=255,
            any::<u32>(),
            any::<u8>(),
            any::<u8>(),
        )
            .prop_map(
                |(msg_id, tag, transfer_size, attributes, term_char)| match msg_id {
                    MsgId::Trigger => Header::trigger(tag),
                    MsgId::DevDepMsgOut => Header {
                        msg_id,
                        tag,
                        transfer_size,
                        attributes,
                        term_char: 0,
                    },
                    MsgId::DevDepMsgIn => Header {
                        msg_id,
                        tag,
                        transfer_size,
                        attributes,
                        term_char,
                    },
                },
            )
    }

    proptest! {
        #[test]
        fn encode_then_decode_is_identity(header in arb_header()) {
            prop_assert_eq!(Header::decode(&header.encode()), Ok(header));
        }

        #[test]
        fn decode_takes_any_bytes_without_panic(bytes in proptest::collection::vec(any::<u8>(), 0..40),
                                                tag in any::<u8>(), requested in any::<u32>()) {
            let any_header = Header::decode(&bytes);
            let reply = Header::decode_reply(&bytes, tag, requested);
            // A reply that passes the strict checks also passes the general ones.
            if let Ok(reply) = reply {
                prop_assert_eq!(any_header, Ok(reply));
                prop_assert!(reply.transfer_size <= requested);
                prop_assert_eq!(reply.tag, tag);
            }
        }

        #[test]
        fn out_frames_are_padded_to_four(len in 0usize..64) {
            let payload = vec![0xA5u8; len];
            let frame = frame_out(&Header::dev_dep_msg_out(1, len as u32, true), &payload);
            prop_assert_eq!(frame.len() % 4, 0);
            prop_assert!(frame.len() - HEADER_LEN - len < 4);
            prop_assert!(frame[HEADER_LEN + len..].iter().all(|&b| b == 0));
        }
    }
}
