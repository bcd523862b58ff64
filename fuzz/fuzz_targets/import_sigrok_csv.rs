//! Fuzz target for the sigrok CSV importer: never a panic; accepted channels have samples and a time step.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use tprf::import::sigrok_csv;

fuzz_target!(|data: &[u8]| {
    if let Ok(import) = sigrok_csv::parse(data, Path::new("s.csv"), "V") {
        assert!(
            import
                .channels
                .iter()
                .all(|c| !c.values.is_empty() && c.dt_s > 0.0)
        );
    }
});
