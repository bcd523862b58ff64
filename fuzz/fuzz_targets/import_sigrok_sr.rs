//! Fuzz target for the sigrok .sr session importer (zip, INI metadata, float32 chunks): never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use tprf::import::sigrok_sr;

fuzz_target!(|data: &[u8]| {
    if let Ok(import) = sigrok_sr::parse(data, Path::new("s.sr"), "V") {
        assert!(
            import
                .channels
                .iter()
                .all(|c| !c.values.is_empty() && c.dt_s > 0.0)
        );
    }
});
