//! The capture reader's parsers on arbitrary bytes: `capture.json` and a waveform CSV. Never a
//! panic; an accepted manifest names only its own data files.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use tprf::capture::{parse_manifest, parse_waveform_csv};

fuzz_target!(|data: &[u8]| {
    if let Ok(manifest) = parse_manifest(data, Path::new("capture.json")) {
        for shot in &manifest.shots {
            assert!(!shot.csv.contains('/') && !shot.bin.contains('/'));
        }
    }
    if let Ok((times, values)) = parse_waveform_csv(data, Path::new("waveform-0001.csv")) {
        assert_eq!(times.len(), values.len());
    }
});
