//! Fuzz target for the plain time,value CSV importer: never a panic; accepted values are finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use tprf::import::plain_csv;

fuzz_target!(|data: &[u8]| {
    if let Ok(import) = plain_csv::parse(data, Path::new("p.csv"), "V") {
        assert_eq!(import.channels.len(), 1);
        assert!(import.channels[0].values.iter().all(|v| v.is_finite()));
    }
});
