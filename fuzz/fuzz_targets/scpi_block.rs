//! The IEEE 488.2 block parser on arbitrary bytes and caps: never a panic, never a payload above
//! the cap, and what it accepts is exactly what the header claimed.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::device::scpi::{parse_block, parse_block_header};

fuzz_target!(|data: &[u8]| {
    let (cap, bytes) = match data {
        [a, b, rest @ ..] => (usize::from(u16::from_le_bytes([*a, *b])), rest),
        _ => (0, data),
    };
    if let Ok(Some(header)) = parse_block_header(bytes, cap) {
        assert!(header.payload_len <= cap);
    }
    if let Ok((payload, rest)) = parse_block(bytes, cap) {
        assert!(payload.len() <= cap);
        assert!(payload.len() + rest.len() < bytes.len());
    }
});
