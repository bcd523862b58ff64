//! The HiSLIP message decoder on arbitrary bytes, as either side reads its peer: it must never
//! panic, never hand out more payload than the limit, and a message it takes must encode back
//! to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::device::transport::hislip::message::{Header, encode_message, take_message};

fuzz_target!(|data: &[u8]| {
    if let Ok(Some(header)) = Header::decode(data) {
        assert_eq!(Header::decode(&header.encode()), Ok(Some(header)));
    }
    if let Ok(Some((header, payload, used))) = take_message(data, 4096) {
        assert!(payload.len() <= 4096);
        let again = encode_message(header.kind, header.control, header.parameter, payload);
        assert_eq!(&again[..], &data[..used]);
    }
});
