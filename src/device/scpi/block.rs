//! IEEE 488.2 definite-length arbitrary blocks: `#`, one digit N, N digits of byte count, the bytes.
//!
//! The parsers here are pure (bytes in, lengths out) so they can be fuzzed and tested alone; the
//! port reads the payload itself, in chunks, once the header has been checked against a cap.

/// Where a block's payload starts and how long it claims to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockHeader {
    /// Bytes of the header itself (`#`, the digit, the count digits).
    pub header_len: usize,
    /// Payload bytes the header claims follow.
    pub payload_len: usize,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BlockError {
    #[error("expected '#' to start a block, found {found:?}")]
    NotABlock { found: String },
    #[error(
        "'#0' (an indefinite-length block) is not supported; ask the instrument for definite-length blocks"
    )]
    Indefinite,
    #[error("the digit after '#' must be 1-9, found {found:?}")]
    BadDigitCount { found: String },
    #[error("the length field {field:?} is not all digits")]
    BadLength { field: String },
    #[error("the block claims {claimed} bytes, more than the {cap} expected for this read")]
    TooLarge { claimed: u64, cap: usize },
    #[error("the block claims {claimed} bytes but only {available} followed")]
    Truncated { claimed: usize, available: usize },
}

/// Parse a block header at the start of `bytes`. `Ok(None)` means more bytes are needed;
/// a claimed length above `cap` is refused before anyone allocates for it.
pub fn parse_block_header(bytes: &[u8], cap: usize) -> Result<Option<BlockHeader>, BlockError> {
    let Some(&first) = bytes.first() else {
        return Ok(None);
    };
    if first != b'#' {
        return Err(BlockError::NotABlock {
            found: super::preview(&bytes[..bytes.len().min(16)]),
        });
    }
    let Some(&digit) = bytes.get(1) else {
        return Ok(None);
    };
    let digits = match digit {
        b'0' => return Err(BlockError::Indefinite),
        b'1'..=b'9' => usize::from(digit - b'0'),
        _ => {
            return Err(BlockError::BadDigitCount {
                found: [digit].escape_ascii().to_string(),
            });
        }
    };
    let Some(field) = bytes.get(2..2 + digits) else {
        return Ok(None);
    };
    // At most nine digits: the count fits in a u64 without overflow checks.
    let mut claimed: u64 = 0;
    for &b in field {
        if !b.is_ascii_digit() {
            return Err(BlockError::BadLength {
                field: field.escape_ascii().to_string(),
            });
        }
        claimed = claimed * 10 + u64::from(b - b'0');
    }
    if claimed > cap as u64 {
        return Err(BlockError::TooLarge { claimed, cap });
    }
    Ok(Some(BlockHeader {
        header_len: 2 + digits,
        payload_len: claimed as usize,
    }))
}

/// Parse a whole block held in memory: the payload and whatever follows it.
pub fn parse_block(bytes: &[u8], cap: usize) -> Result<(&[u8], &[u8]), BlockError> {
    let header = match parse_block_header(bytes, cap)? {
        Some(header) => header,
        None => {
            return Err(BlockError::Truncated {
                claimed: 0,
                available: bytes.len(),
            });
        }
    };
    let rest = &bytes[header.header_len..];
    if rest.len() < header.payload_len {
        return Err(BlockError::Truncated {
            claimed: header.payload_len,
            available: rest.len(),
        });
    }
    Ok(rest.split_at(header.payload_len))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parses_a_well_formed_block_and_leaves_the_terminator() {
        let (payload, rest) = parse_block(b"#15hello\n", 100).unwrap();
        assert_eq!(payload, b"hello");
        assert_eq!(rest, b"\n");
        let (payload, rest) = parse_block(b"#9000000003abc", 3).unwrap();
        assert_eq!((payload, rest), (&b"abc"[..], &b""[..]));
    }

    #[test]
    fn asks_for_more_bytes_until_the_header_is_complete() {
        for partial in [&b""[..], b"#", b"#3", b"#312"] {
            assert_eq!(parse_block_header(partial, 1000), Ok(None), "{partial:?}");
        }
        assert_eq!(
            parse_block_header(b"#3123", 1000),
            Ok(Some(BlockHeader {
                header_len: 5,
                payload_len: 123
            }))
        );
    }

    #[test]
    fn refuses_a_huge_claim_before_allocating() {
        assert_eq!(
            parse_block_header(b"#9999999999", 1 << 20),
            Err(BlockError::TooLarge {
                claimed: 999_999_999,
                cap: 1 << 20
            })
        );
    }

    #[test]
    fn names_each_malformation() {
        assert!(matches!(
            parse_block_header(b"1,2,3", 10),
            Err(BlockError::NotABlock { .. })
        ));
        assert_eq!(
            parse_block_header(b"#0abc", 10),
            Err(BlockError::Indefinite)
        );
        assert!(matches!(
            parse_block_header(b"#x12", 10),
            Err(BlockError::BadDigitCount { .. })
        ));
        assert!(matches!(
            parse_block_header(b"#31a3", 10),
            Err(BlockError::BadLength { .. })
        ));
        assert_eq!(
            parse_block(b"#210abc", 10),
            Err(BlockError::Truncated {
                claimed: 10,
                available: 3
            })
        );
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_and_never_exceed_the_cap(bytes in proptest::collection::vec(any::<u8>(), 0..64), cap in 0usize..100) {
            if let Ok((payload, rest)) = parse_block(&bytes, cap) {
                prop_assert!(payload.len() <= cap);
                prop_assert!(payload.len() + rest.len() < bytes.len());
            }
        }

        #[test]
        fn any_payload_round_trips(payload in proptest::collection::vec(any::<u8>(), 0..300)) {
            let count = payload.len().to_string();
            let mut block = format!("#{}{}", count.len(), count).into_bytes();
            block.extend_from_slice(&payload);
            block.push(b'\n');
            let (parsed, rest) = parse_block(&block, payload.len()).unwrap();
            prop_assert_eq!(parsed, &payload[..]);
            prop_assert_eq!(rest, b"\n");
        }
    }
}
