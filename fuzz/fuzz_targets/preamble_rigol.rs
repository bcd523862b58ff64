//! The Rigol preamble parser on arbitrary text: never a panic, and anything it accepts is a
//! usable time axis and point count.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::device::scope::{MAX_POINTS, rigol::parse_preamble};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(p) = parse_preamble(text) {
        assert!(p.points >= 1 && p.points <= MAX_POINTS);
        assert!(p.dt_s.is_finite() && p.dt_s > 0.0 && p.t0_s.is_finite());
    }
});
