//! Fuzz target for the ams TMF882x text-stream parser: never a panic; every frame it keeps has 9 zones and its 31 lines.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::import::ams_text;

fuzz_target!(|data: &[u8]| {
    let log = ams_text::parse(data);
    for frame in log.frames() {
        assert_eq!(frame.frame.zones.len(), ams_text::CHANNELS - 1);
        assert_eq!(frame.raw.lines().count(), 31);
    }
});
