//! The capture reader's parsers on arbitrary bytes: `capture.json` (either kind), a waveform CSV
//! and a histogram frame's CSV. Never a panic; an accepted manifest names only its own data files.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use tprf::capture::{Manifest, parse_frame_csv, parse_manifest, parse_waveform_csv};

fuzz_target!(|data: &[u8]| {
    match parse_manifest(data, Path::new("capture.json")) {
        Ok(Manifest::Scope(manifest)) => {
            for shot in &manifest.shots {
                assert!(!shot.csv.contains('/') && !shot.bin.contains('/'));
            }
        }
        Ok(Manifest::Histogram(manifest)) => {
            for frame in &manifest.frames {
                assert!(!frame.csv.contains('/'));
                assert!(frame.raw.as_ref().is_none_or(|r| !r.contains('/')));
            }
        }
        Err(_) => {}
    }
    if let Ok((zones, reference)) =
        parse_frame_csv(data, Path::new("histogram-0001.csv"), 2, true, 3)
    {
        assert!(zones.len() == 2 && reference.is_some());
    }
    if let Ok((times, values)) = parse_waveform_csv(data, Path::new("waveform-0001.csv")) {
        assert_eq!(times.len(), values.len());
    }
});
