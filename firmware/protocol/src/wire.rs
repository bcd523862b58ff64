//! Little-endian field writers and readers: the writer streams into the COBS encoder and the CRC
//! at once (no intermediate payload buffer), the reader walks a body whose length was checked.

use crate::error::{DecodeError, EncodeError};
use crate::frame::CRC16;

/// Writes a payload through COBS into the caller's buffer, updating the CRC as it goes.
pub(crate) struct Writer<'a> {
    cobs: cobs::CobsEncoder<'a>,
    crc: crc::Digest<'static, u16>,
    capacity: usize,
}

impl<'a> Writer<'a> {
    /// Fails up front if `out` cannot hold a payload of `payload_len` bytes once encoded, so the
    /// pushes below cannot run out of room.
    pub(crate) fn new(out: &'a mut [u8], payload_len: usize) -> Result<Self, EncodeError> {
        let needed = cobs::max_encoding_length(payload_len) + 1;
        if out.len() < needed {
            return Err(EncodeError {
                needed,
                available: out.len(),
            });
        }
        let capacity = out.len();
        Ok(Writer {
            cobs: cobs::CobsEncoder::new(out),
            crc: CRC16.digest(),
            capacity,
        })
    }

    fn raw(&mut self, bytes: &[u8]) {
        // Cannot fail: `new` checked the worst-case encoded length.
        let _ = self.cobs.push(bytes);
    }

    pub(crate) fn bytes(&mut self, bytes: &[u8]) {
        self.crc.update(bytes);
        self.raw(bytes);
    }

    pub(crate) fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }

    pub(crate) fn u16(&mut self, v: u16) {
        self.bytes(&v.to_le_bytes());
    }

    pub(crate) fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }

    pub(crate) fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }

    pub(crate) fn bool(&mut self, v: bool) {
        self.u8(v as u8);
    }

    /// Appends the CRC (not itself covered by the CRC), the COBS end and the zero delimiter;
    /// returns the number of bytes written to the caller's buffer.
    pub(crate) fn finish(mut self) -> usize {
        let crc = self.crc.clone().finalize();
        self.raw(&crc.to_le_bytes());
        let n = self.cobs.finalize();
        // The caller writes the delimiter at `n`; the constructor reserved room for it.
        debug_assert!(n < self.capacity);
        n
    }
}

/// Reads fixed-width fields from a body whose exact length the caller already checked.
pub(crate) struct Reader<'a> {
    body: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(body: &'a [u8]) -> Self {
        Reader { body, pos: 0 }
    }

    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        // Length was checked against the kind's fixed body length before any read; a short body
        // reads as zeros rather than panicking should that ever be violated.
        if let Some(src) = self.body.get(self.pos..self.pos + N) {
            out.copy_from_slice(src);
        }
        self.pos += N;
        out
    }

    pub(crate) fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }

    pub(crate) fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }

    pub(crate) fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }

    pub(crate) fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }

    pub(crate) fn bool(&mut self, field: &'static str) -> Result<bool, DecodeError> {
        match self.u8() {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(DecodeError::BadField {
                field,
                value: v as u32,
            }),
        }
    }
}

/// Checks a body's length against its kind's fixed length.
pub(crate) fn expect_len(kind: u8, body: &[u8], expected: usize) -> Result<(), DecodeError> {
    if body.len() == expected {
        Ok(())
    } else {
        Err(DecodeError::WrongLength {
            kind,
            expected,
            found: body.len(),
        })
    }
}
