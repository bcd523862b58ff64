//! The GET_CAPABILITIES reply decoder (and the other control-reply decoders) on arbitrary
//! bytes: no panic, and an accepted reply re-encodes to one that decodes the same.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::device::transport::usbtmc::control;

fuzz_target!(|data: &[u8]| {
    if let Ok(caps) = control::decode_capabilities(data) {
        assert_eq!(control::decode_capabilities(&caps.encode()), Ok(caps));
    }
    let _ = control::decode_initiate_abort(data);
    let _ = control::decode_check_abort(data);
    let _ = control::decode_initiate_clear(data);
    let _ = control::decode_check_clear(data);
    let _ = control::decode_status_byte(data);
});
