//! The Siglent wave-descriptor parser on arbitrary bytes: never a panic, and anything it accepts
//! is a usable point count and time axis for the channel asked for.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tprf::device::scope::{MAX_POINTS, wavedesc::parse};

fuzz_target!(|data: &[u8]| {
    let Some((&channel, bytes)) = data.split_first() else {
        return;
    };
    if let Ok(d) = parse(bytes, channel) {
        assert!(d.points >= 1 && d.points <= MAX_POINTS);
        assert!(d.horiz_interval.is_finite() && d.horiz_interval > 0.0);
        assert!(d.horiz_offset.is_finite() && d.channel == channel);
    }
});
