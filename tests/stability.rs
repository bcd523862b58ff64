//! The numerical stability suite (`tprf::stability`, also `tprf stability`): every case passes.

use tprf::stability::{run_suite, table};

/// Peak resident memory of this process in KiB (Linux), for the million-bin case's claim that
/// memory stays reasonable; `None` where /proc is not available.
fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn every_stability_case_passes() {
    let started = std::time::Instant::now();
    let results = run_suite();
    let elapsed = started.elapsed();
    let report = table(&results, 120);
    eprintln!("{report}wall time {elapsed:.1?}");
    assert!(
        results.len() >= 9,
        "the suite has {} cases, fewer than the 9 issue 3 asks for",
        results.len()
    );
    let failed: Vec<&str> = results
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.name.as_str())
        .collect();
    assert!(failed.is_empty(), "failed: {failed:?}\n{report}");
    if let Some(kib) = peak_rss_kib() {
        // The million-bin window's result is 61 MiB and the path tracer's accumulators for it
        // a few times that (measured 420 MiB peak for the whole suite); a dense per-sample copy or
        // a kernel as long as the window would show as gigabytes.
        // The search for twice-scattered light once held 1.9 GB of pieces on the coincident
        // planes (a depth-first walk along the window's rim); this limit caught it.
        eprintln!("peak resident memory {} MiB", kib >> 10);
        assert!(kib < 1 << 20, "peak resident memory {} MiB", kib >> 10);
    }
}
