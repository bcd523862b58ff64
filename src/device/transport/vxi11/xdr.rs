//! XDR (RFC 4506), the part ONC RPC and VXI-11 use: big-endian 32-bit integers, booleans as
//! integers 0 or 1, and variable-length opaque data and strings as a 32-bit length, the bytes,
//! and zero padding to a multiple of four. Pure: a writer that appends to a vector and a reader
//! over a borrowed slice, every read checked against what is left.

/// Why XDR bytes could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum XdrError {
    #[error("the {field} needs {needed} bytes, only {left} are left")]
    Short {
        field: &'static str,
        needed: usize,
        left: usize,
    },
    #[error("the {field} claims {claimed} bytes, more than the {limit} allowed")]
    TooLong {
        field: &'static str,
        claimed: u32,
        limit: usize,
    },
    #[error("the {field} is {value}, not a boolean (0 or 1)")]
    BadBool { field: &'static str, value: u32 },
}

/// Appends XDR items to a byte vector.
#[derive(Debug, Default, Clone)]
pub struct XdrWriter {
    pub bytes: Vec<u8>,
}

impl XdrWriter {
    pub fn new() -> Self {
        XdrWriter::default()
    }

    pub fn u32(&mut self, value: u32) -> &mut Self {
        self.bytes.extend_from_slice(&value.to_be_bytes());
        self
    }

    pub fn i32(&mut self, value: i32) -> &mut Self {
        self.u32(value as u32)
    }

    pub fn bool(&mut self, value: bool) -> &mut Self {
        self.u32(u32::from(value))
    }

    /// Variable-length opaque data: length, bytes, padding. A slice longer than `u32::MAX`
    /// cannot be written in XDR; callers bound their data far below that.
    pub fn opaque(&mut self, data: &[u8]) -> &mut Self {
        let len = u32::try_from(data.len()).unwrap_or(u32::MAX);
        self.u32(len);
        self.bytes.extend_from_slice(&data[..len as usize]);
        let pad = (4 - (len as usize % 4)) % 4;
        self.bytes.extend_from_slice(&[0u8; 3][..pad]);
        self
    }

    pub fn finish(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.bytes)
    }
}

/// Reads XDR items from a slice, front to back.
#[derive(Debug, Clone)]
pub struct XdrReader<'a> {
    rest: &'a [u8],
}

impl<'a> XdrReader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        XdrReader { rest: bytes }
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> &'a [u8] {
        self.rest
    }

    fn take(&mut self, field: &'static str, n: usize) -> Result<&'a [u8], XdrError> {
        if self.rest.len() < n {
            return Err(XdrError::Short {
                field,
                needed: n,
                left: self.rest.len(),
            });
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Ok(head)
    }

    pub fn u32(&mut self, field: &'static str) -> Result<u32, XdrError> {
        let b = self.take(field, 4)?;
        Ok(u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    }

    pub fn i32(&mut self, field: &'static str) -> Result<i32, XdrError> {
        Ok(self.u32(field)? as i32)
    }

    pub fn bool(&mut self, field: &'static str) -> Result<bool, XdrError> {
        match self.u32(field)? {
            0 => Ok(false),
            1 => Ok(true),
            value => Err(XdrError::BadBool { field, value }),
        }
    }

    /// Variable-length opaque data of at most `limit` bytes; the claim is checked before
    /// anything is taken, and padding is skipped (its value is not checked: RFC 4506 says
    /// senders write zeros, and a reader gains nothing by refusing other bytes there).
    pub fn opaque(&mut self, field: &'static str, limit: usize) -> Result<&'a [u8], XdrError> {
        let claimed = self.u32(field)?;
        if claimed as usize > limit {
            return Err(XdrError::TooLong {
                field,
                claimed,
                limit,
            });
        }
        let data = self.take(field, claimed as usize)?;
        let pad = (4 - (claimed as usize % 4)) % 4;
        self.take(field, pad)?;
        Ok(data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn opaque_is_padded_to_four_bytes() {
        let bytes = XdrWriter::new().opaque(b"inst0").finish();
        assert_eq!(bytes, b"\0\0\0\x05inst0\0\0\0");
        let mut reader = XdrReader::new(&bytes);
        assert_eq!(reader.opaque("device", 64).unwrap(), b"inst0");
        assert!(reader.remaining().is_empty());
    }

    #[test]
    fn claims_beyond_the_limit_or_the_data_are_errors() {
        let bytes = XdrWriter::new().u32(1000).finish();
        assert!(matches!(
            XdrReader::new(&bytes).opaque("data", 10),
            Err(XdrError::TooLong { claimed: 1000, .. })
        ));
        assert!(matches!(
            XdrReader::new(&bytes).opaque("data", 2000),
            Err(XdrError::Short { needed: 1000, .. })
        ));
        assert!(matches!(
            XdrReader::new(&[0, 0, 0, 2]).bool("flag"),
            Err(XdrError::BadBool { value: 2, .. })
        ));
    }

    proptest! {
        #[test]
        fn items_round_trip(a in any::<u32>(), b in any::<i32>(), c in any::<bool>(),
                            data in proptest::collection::vec(any::<u8>(), 0..40)) {
            let bytes = XdrWriter::new().u32(a).i32(b).bool(c).opaque(&data).finish();
            prop_assert_eq!(bytes.len() % 4, 0);
            let mut r = XdrReader::new(&bytes);
            prop_assert_eq!(r.u32("a").unwrap(), a);
            prop_assert_eq!(r.i32("b").unwrap(), b);
            prop_assert_eq!(r.bool("c").unwrap(), c);
            prop_assert_eq!(r.opaque("d", 40).unwrap(), &data[..]);
            prop_assert!(r.remaining().is_empty());
        }
    }
}
