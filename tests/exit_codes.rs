//! The exit codes README.md's table promises, each produced through the real binary: 0 success,
//! 1 input error, 2 usage error, 3 verification failed, 4 device fault, 5 incomplete capture,
//! 130 Ctrl-C.

mod common;

use common::repo_path;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

fn code(o: &Output) -> Option<i32> {
    o.status.code()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn success_input_and_usage_errors() {
    let plane = repo_path("scenes/plane.json");
    let o = tprf().arg("check").arg(&plane).output().unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let o = tprf()
        .args(["render", "no-such-scene.json"])
        .output()
        .unwrap();
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
    // A command line that does not parse: clap's own code.
    let o = tprf().args(["render"]).output().unwrap();
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    let o = tprf().args(["render", "--no-such-flag"]).output().unwrap();
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    // --help is not an error.
    let o = tprf().args(["render", "--help"]).output().unwrap();
    assert_eq!(code(&o), Some(0));
}

/// Record a small capture from the in-process mock into `dir`.
fn mock_capture(dir: &Path, shots: &str) -> Command {
    let mut c = tprf();
    c.args(["capture", "--device", "mock::rigol", "--shots", shots])
        .args(["--points", "2000", "-o"])
        .arg(dir);
    c
}

#[test]
fn a_capture_that_fails_verification_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("cap");
    let o = mock_capture(&bundle, "2").output().unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let o = tprf().arg("replay").arg(&bundle).output().unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    // One byte of one shot's raw samples changed: its checksum no longer matches.
    let bin = bundle.join("waveform-0002.bin");
    let mut bytes = std::fs::read(&bin).unwrap();
    bytes[10] ^= 0x40;
    std::fs::write(&bin, bytes).unwrap();
    let o = tprf().arg("replay").arg(&bundle).output().unwrap();
    assert_eq!(code(&o), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("SHA-256"), "{}", stderr(&o));
    // A shot file that is gone fails verification too.
    std::fs::remove_file(bundle.join("waveform-0001.csv")).unwrap();
    let o = tprf().arg("replay").arg(&bundle).output().unwrap();
    assert_eq!(code(&o), Some(3), "{}", stderr(&o));
    // A folder without a capture is an input error, not a failed verification.
    let o = tprf().arg("replay").arg(dir.path()).output().unwrap();
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
}

#[test]
fn an_instrument_that_cannot_be_reached_exits_4_and_a_malformed_resource_1() {
    // A loopback port nothing listens on: bound, then released.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dir = tempfile::tempdir().unwrap();
    let o = tprf()
        .args([
            "capture",
            "--device",
            &format!("TCPIP0::127.0.0.1::{port}::SOCKET"),
            "-o",
        ])
        .arg(dir.path().join("cap"))
        .output()
        .unwrap();
    assert_eq!(code(&o), Some(4), "{}", stderr(&o));
    let o = tprf()
        .args(["capture", "--device", "TCPIP0::::SOCKET", "-o"])
        .arg(dir.path().join("cap2"))
        .output()
        .unwrap();
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
}

/// Wait until `path` exists (at most 120 s; then `child` is ended and the test fails).
fn wait_for(path: &Path, child: &mut std::process::Child) {
    let started = Instant::now();
    while !path.exists() {
        if started.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("{} did not appear", path.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(unix)]
fn interrupt(child: &std::process::Child) {
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
}

#[cfg(unix)]
#[test]
fn ctrl_c_exits_130_keeping_what_was_finished() {
    let dir = tempfile::tempdir().unwrap();
    // A render of about 10^9 paths (minutes): interrupted, it leaves no partial output behind.
    let out = dir.path().join("big.csv");
    let mut child = tprf()
        .arg("render")
        .arg(repo_path("scenes/plane.json"))
        .args(["--samples", "1000000000", "-o"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The output's temporary file (a random name beside it) appears before the render starts.
    let started = Instant::now();
    while names_in(dir.path()).is_empty() {
        if started.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("no temporary output appeared");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    interrupt(&child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(code(&o), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    assert_eq!(
        names_in(dir.path()),
        Vec::<String>::new(),
        "a file left behind"
    );
    assert!(!out.exists());

    // A capture stops between shots and keeps the shots taken.
    let bundle = dir.path().join("cap");
    let mut child = mock_capture(&bundle, "1000000")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(&bundle.join("waveform-0001.csv"), &mut child);
    interrupt(&child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(code(&o), Some(130), "{}", stderr(&o));
    // Verified, but a capture that stopped early is not the measurement asked for: code 5
    // unless accepted.
    let o = tprf().arg("replay").arg(&bundle).output().unwrap();
    assert_eq!(code(&o), Some(5), "{}", stderr(&o));
    assert!(stderr(&o).contains("--accept-incomplete"), "{}", stderr(&o));
    let o = tprf()
        .arg("replay")
        .arg(&bundle)
        .arg("--accept-incomplete")
        .output()
        .unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("complete   false"));
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}
