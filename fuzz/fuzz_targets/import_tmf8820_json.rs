//! Fuzz target for the TMF8820 robot-rig JSON importer: never a panic; an accepted list has 9-zone records.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use tprf::import::tmf8820_json;

fuzz_target!(|data: &[u8]| {
    if let Ok(records) = tmf8820_json::parse(data, Path::new("distance_data.json")) {
        assert!(!records.is_empty());
        assert!(
            records
                .iter()
                .all(|r| r.frame.zones.len() == tmf8820_json::ZONES)
        );
    }
});
