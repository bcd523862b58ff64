//! Long commands keep what they finished and show it as they go: `stability` prints each case's
//! row as the case ends, and an interrupted `convergence` keeps every row it finished.

mod common;

use common::repo_path;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

#[test]
fn stability_prints_each_case_as_it_ends() {
    let started = Instant::now();
    let mut child = tprf()
        .arg("stability")
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    assert!(lines.next().unwrap().unwrap().starts_with("CASE"));
    let first_row = lines.next().unwrap().unwrap();
    assert!(first_row.contains("PASS"), "{first_row}");
    let first_at = started.elapsed();
    let rest: Vec<String> = lines.map(Result::unwrap).collect();
    assert!(child.wait().unwrap().success(), "{rest:?}");
    let all_at = started.elapsed();
    // The suite runs for seconds after its first case; printed only at the end, the first row
    // would come milliseconds before the last line.
    assert!(
        all_at - first_at > Duration::from_millis(500) && first_at < all_at / 2,
        "first row after {first_at:?}, the rest after {all_at:?}"
    );
    assert!(rest.iter().any(|l| l.contains("cases passed")), "{rest:?}");
}

#[cfg(unix)]
#[test]
fn interrupted_convergence_keeps_the_rows_it_finished() {
    let dir = tempfile::tempdir().unwrap();
    let prefix = dir.path().join("plane");
    let csv = dir.path().join("plane.csv");
    // Path runs from 1024 samples up by 4x to 2^40: the first rows take milliseconds, the
    // last ones days.
    let mut child = tprf()
        .arg("convergence")
        .arg(repo_path("scenes/plane.json"))
        .args(["--reference", "analytic", "--methods", "path"])
        .args(["--max-samples", "1099511627776", "-o"])
        .arg(&prefix)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    // Header plus three rows.
    while std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) < 4 {
        if started.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("no rows in {} after 120 s", csv.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert!(rows.len() >= 3, "{text}");
    for (row, samples) in rows.iter().zip(["1024", "4096", "16384"]) {
        assert!(
            row.starts_with(&format!("path,{samples},samples_per_pixel,")),
            "{row}"
        );
        assert_eq!(row.split(',').count(), 10, "{row}");
    }
}
