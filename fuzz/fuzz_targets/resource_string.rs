//! The resource-string parser on arbitrary text: no panic, and a parsed resource displays as
//! text that parses back to the same resource.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::device::resource::parse;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(resource) = parse(text) {
            assert_eq!(parse(&resource.to_string()), Ok(resource));
        }
    }
});
