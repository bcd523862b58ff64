//! The frame: `version, kind, tag, body, CRC-16` COBS-encoded and closed by a zero byte.
//! Encoding streams into the caller's buffer; decoding undoes COBS in place and checks the CRC
//! before looking at any field, so a corrupted version or kind byte reads as a CRC error.

use crate::PROTOCOL_VERSION;
use crate::error::{DecodeError, EncodeError};
use crate::wire::Writer;

/// CRC-16/IBM-3740 (the "CCITT-FALSE" polynomial 0x1021, init 0xFFFF): detects every burst of up
/// to 16 flipped bits, and any odd number of flipped bits, in frames of the length used here.
pub(crate) const CRC16: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740);

/// Bytes of a payload that are not body: version, kind, tag (2), CRC (2).
pub const FRAME_OVERHEAD: usize = 6;

/// A decoded frame whose CRC and version were checked: the kind, the tag and the body (still raw).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawFrame<'a> {
    pub kind: u8,
    /// Chosen by the host per request and echoed in the reply; 0 in unsolicited frames.
    pub tag: u16,
    pub body: &'a [u8],
}

/// Decodes one frame in place: `buf` holds the bytes between two delimiters (a trailing zero is
/// allowed and ignored). Never panics, whatever the bytes.
pub fn decode_frame(buf: &mut [u8]) -> Result<RawFrame<'_>, DecodeError> {
    let end = buf.iter().position(|b| *b == 0).unwrap_or(buf.len());
    let buf = &mut buf[..end];
    if buf.is_empty() {
        return Err(DecodeError::Empty);
    }
    let len = cobs::decode_in_place(buf).map_err(|_| DecodeError::Cobs)?;
    let payload = &buf[..len];
    if payload.len() < FRAME_OVERHEAD {
        return Err(DecodeError::TooShort { len: payload.len() });
    }
    let (covered, crc_bytes) = payload.split_at(payload.len() - 2);
    let received = u16::from_le_bytes([crc_bytes[0], crc_bytes[1]]);
    let computed = CRC16.checksum(covered);
    if computed != received {
        return Err(DecodeError::Crc { computed, received });
    }
    if covered[0] != PROTOCOL_VERSION {
        return Err(DecodeError::Version { found: covered[0] });
    }
    Ok(RawFrame {
        kind: covered[1],
        tag: u16::from_le_bytes([covered[2], covered[3]]),
        body: &covered[4..],
    })
}

/// Encodes a frame of `body_len` body bytes written by `body` into `out`; returns the number of
/// bytes written, the closing zero included.
pub(crate) fn encode_frame(
    out: &mut [u8],
    kind: u8,
    tag: u16,
    body_len: usize,
    body: impl FnOnce(&mut Writer<'_>),
) -> Result<usize, EncodeError> {
    let n = {
        let mut w = Writer::new(&mut *out, FRAME_OVERHEAD + body_len)?;
        w.u8(PROTOCOL_VERSION);
        w.u8(kind);
        w.u16(tag);
        body(&mut w);
        w.finish()
    };
    out[n] = 0;
    Ok(n + 1)
}
