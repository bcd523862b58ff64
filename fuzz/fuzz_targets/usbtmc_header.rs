//! The USBTMC bulk header decoder on arbitrary bytes: it must never panic, and whatever it
//! accepts must encode back to a header that decodes to the same value.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::device::transport::usbtmc::header::Header;

fuzz_target!(|data: &[u8]| {
    if let Ok(header) = Header::decode(data) {
        assert_eq!(Header::decode(&header.encode()), Ok(header));
    }
    // The first five bytes pick the outstanding bTag and the requested size; the rest is the
    // device's reply.
    if let [tag, r0, r1, r2, r3, reply @ ..] = data {
        let requested = u32::from_le_bytes([*r0, *r1, *r2, *r3]);
        if let Ok(header) = Header::decode_reply(reply, *tag, requested) {
            assert_eq!(header.tag, *tag);
            assert!(header.transfer_size <= requested);
        }
    }
});
