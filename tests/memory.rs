//! Peak memory of a large render against the size of its own output (issue 16, part 5): the
//! Cornell box at 256 x 256 pixels, 1000 bins and 10 layers (bounces 0..=8 and the rest), path
//! traced and written as `.npz`. Alone in its test binary so that the process's peak is this
//! render's.

mod common;

use std::io::{self, Seek, SeekFrom, Write};
use tprf::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};

/// A writer that keeps nothing and remembers how long the file it stands for would be.
#[derive(Default)]
struct SizeOnly {
    position: u64,
    length: u64,
}

impl Write for SizeOnly {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.position += buf.len() as u64;
        self.length = self.length.max(self.position);
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Seek for SizeOnly {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        let at = |base: u64, delta: i64| {
            base.checked_add_signed(delta)
                .ok_or_else(|| io::Error::other("seek before the start"))
        };
        self.position = match to {
            SeekFrom::Start(p) => p,
            SeekFrom::Current(d) => at(self.position, d)?,
            SeekFrom::End(d) => at(self.length, d)?,
        };
        Ok(self.position)
    }
}

/// This process's peak resident set, bytes.
fn peak_resident_bytes() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status")
        .expect("/proc/self/status: the peak-memory test needs Linux's /proc");
    let line = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .expect("no VmHWM line in /proc/self/status");
    let kib: u64 = line
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .expect("VmHWM is not a number of kB");
    kib * 1024
}

#[test]
fn a_256_by_256_render_of_1000_bins_and_10_layers_peaks_within_1_5_times_its_npz() {
    let text = std::fs::read_to_string(common::repo_path("scenes/cornell-box.json")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    doc["eye"]["field_of_view"]["width"] = 256.into();
    doc["eye"]["field_of_view"]["height"] = 256.into();
    doc["eye"]["bins"]["count"] = 1000.into();
    // A 40 ns pulse, longer than the 33 ns window: every contribution spreads over every bin
    // after its arrival, so a few samples per pixel fill the arrays (memory pages never written
    // are never resident, and a converged render writes nearly all of them).
    doc["lights"][0]["emission"] = serde_json::json!({ "type": "rect", "width_s": 4e-8 });
    // 8.1 GiB of result by the scene check's own count, past its default limit of 4 GiB.
    let scene = tprf::scene::parse_with_limit(
        std::path::Path::new("cornell-256x256x1000.json"),
        &doc.to_string(),
        16 << 30,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let max_bounces = 8;
    // Four samples per pixel in batches of one: every bin a path reaches has a nonzero error, so
    // the error arrays are as resident as the values.
    let settings = RenderSettings {
        samples: 4,
        seed: 7,
        max_bounces,
        max_depth: DEFAULT_MAX_DEPTH,
        ..Default::default()
    };
    let (tprf, _) = render(&scene, Method::Path, &settings, &|_| {}).expect("render");
    assert_eq!(tprf.layer_count(), 10);
    let filled = |values: &[f64]| values.iter().filter(|&&v| v != 0.0).count() as f64;
    let layers_filled: f64 = tprf.layers.iter().map(|l| filled(l)).sum::<f64>()
        / (tprf.layer_count() * tprf.total.len()) as f64;
    let errors_filled =
        tprf.total_error.iter().filter(|&&e| e > 0.0).count() as f64 / tprf.total.len() as f64;
    eprintln!(
        "nonzero: total {:.3}, layers {layers_filled:.3}, total errors {errors_filled:.3}",
        filled(&tprf.total) / tprf.total.len() as f64
    );
    assert!(
        errors_filled > 0.5,
        "the render fills too little of its arrays to measure their memory"
    );
    // Pages of the result never written are never resident: a few samples fill the total but
    // only part of the deep layers, where a converged render fills nearly all. Write one value
    // in every page of every array, so the measurement is of a result that is resident in full.
    let mut tprf = tprf;
    let touch = |page: &mut [u8]| {
        for at in (0..page.len()).step_by(4096) {
            // SAFETY: `at` is inside the slice; the byte is written back unchanged.
            unsafe { std::ptr::write_volatile(&mut page[at], page[at]) };
        }
    };
    let as_bytes_f64 = |v: &mut Vec<f64>| -> &mut [u8] {
        // SAFETY: f64 has no invalid bit patterns and u8 no alignment needs.
        unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<u8>(), v.len() * 8) }
    };
    let as_bytes_f32 = |v: &mut Vec<f32>| -> &mut [u8] {
        // SAFETY: as above.
        unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<u8>(), v.len() * 4) }
    };
    for layer in tprf
        .layers
        .iter_mut()
        .chain(std::iter::once(&mut tprf.total))
    {
        touch(as_bytes_f64(layer));
    }
    for errors in tprf
        .layer_error
        .iter_mut()
        .chain(std::iter::once(&mut tprf.total_error))
    {
        touch(as_bytes_f32(errors));
    }
    let mut npz = SizeOnly::default();
    tprf::output::write_npz(&tprf, &mut npz).expect("write .npz");
    let peak = peak_resident_bytes();
    let ratio = peak as f64 / npz.length as f64;
    eprintln!(
        "peak resident {:.3} GB, .npz {:.3} GB, ratio {ratio:.3} (the whole result resident)",
        peak as f64 / 1e9,
        npz.length as f64 / 1e9
    );
    // The output holds 12 f64 arrays (total, its standard error, 10 layers) of 65.5M bins.
    assert!(npz.length > 12 * 65_536 * 1000 * 8, "{} bytes", npz.length);
    // What this does not see: a render that fills every bin holds its whole result while the
    // last work items' sums wait for the reduction, at most the path tracer's 256 MiB batch
    // budget (render/path.rs, BATCH_MEMORY_BYTES); it is added here.
    let ratio_full = (peak + (256 << 20)) as f64 / npz.length as f64;
    assert!(
        ratio_full <= 1.5,
        "peak {peak} bytes plus 256 MiB is {ratio_full:.3} x the .npz"
    );
}
