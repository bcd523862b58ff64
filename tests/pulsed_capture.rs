//! `tprf capture --rig`: tprf's rig fires the light of every shot and triggers the scope, one
//! bundle records both. In process (`--rig mock::tprf-rig`, the firmware core on a pulser-only
//! simulated board, its trigger output wired to the mock scope's trigger input) and over a real
//! pseudo-terminal and socket (`tprf mock-rig --binary --scope-port 0`, another process).
//!
//! What must hold: a wired mock scope does not trigger until the rig fires (every dialect); each
//! shot records the burst the firmware booked for it; the firmware's safety refusals reach the
//! user before anything is armed; the interlock opening mid-capture ends it with every shot
//! taken kept, the firmware's reason recorded.
#![cfg(unix)]

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;
use tprf::capture::{Manifest, read_capture};
use tprf::device::scope::{Dialect, ScopeError};
use tprf::mock::trigger_line::TriggerLine;
use tprf::open::{ConnectOptions, connect};

fn tprf(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
        .args(args)
        .arg("-o")
        .arg(dir)
        .output()
        .expect("run tprf")
}

fn manifest(dir: &Path) -> tprf::capture::ScopeManifest {
    let text = std::fs::read(dir.join("capture.json")).expect("capture.json");
    match tprf::capture::parse_manifest(&text, &dir.join("capture.json")).expect("a manifest") {
        Manifest::Scope(m) => m,
        other => panic!("not a scope capture: {:?}", other.kind()),
    }
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_wired_mock_scope_triggers_only_when_the_rig_fires() {
    for dialect in Dialect::ALL {
        let line = TriggerLine::new();
        let options = ConnectOptions {
            mock_trigger_line: Some(line.clone()),
            ..ConnectOptions::default()
        };
        let mut c = connect(&format!("mock::{}", dialect.name()), &options).expect("connect");
        c.scope.single().expect("arm");
        // The Tektronix driver waits in *OPC?, which a wired mock answers only after the edge
        // (after 30 s without one): its no-edge case would cost that long, so it is left to
        // the polling dialects.
        if dialect != Dialect::Tektronix {
            match c.scope.wait_for_trigger(Duration::from_millis(300)) {
                Err(ScopeError::TriggerTimeout { .. }) => {}
                other => panic!("{dialect}: armed without an edge gave {other:?}"),
            }
        }
        let rig = line.clone();
        let fire = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(100));
            rig.publish(1);
        });
        c.scope
            .wait_for_trigger(Duration::from_secs(10))
            .unwrap_or_else(|e| panic!("{dialect}: the edge came but {e}"));
        fire.join().unwrap();
        // The next shot needs an edge of its own.
        c.scope.single().expect("arm again");
        if dialect != Dialect::Tektronix {
            assert!(
                c.scope
                    .wait_for_trigger(Duration::from_millis(300))
                    .is_err(),
                "{dialect}: an old edge triggered a new shot"
            );
        }
    }
}

#[test]
fn each_shot_records_the_burst_that_lit_it_and_the_waveforms_are_the_scenes() {
    let tmp = tempfile::tempdir().unwrap();
    let (pulsed, plain) = (tmp.path().join("pulsed"), tmp.path().join("plain"));
    let common = [
        "capture",
        "--device",
        "mock::rigol-ds1000z",
        "--shots",
        "5",
        "--seconds-per-div",
        "100e-9",
    ];
    let out = tprf(
        &[&common[..], &["--rig", "mock::tprf-rig"]].concat(),
        &pulsed,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let out = tprf(&common, &plain);
    assert!(out.status.success(), "{}", stderr(&out));

    let m = manifest(&pulsed);
    assert!(m.complete);
    let pulser = m.pulser.as_ref().expect("the pulser recorded");
    assert_eq!(pulser.resource, "mock::tprf-rig");
    assert_eq!(pulser.board, "simulated");
    assert_eq!((pulser.pulse.width_ns, pulser.pulse.count), (10, 1));
    assert_eq!(pulser.trigger_channel, 2);
    let settings = m.settings.expect("settings");
    assert_eq!(
        settings.trigger.channel, 2,
        "the scope triggers on the rig's line"
    );
    // One pulse per shot, booked by the firmware before its status was read.
    let fired: Vec<u64> = m
        .shots
        .iter()
        .map(|s| s.fire.unwrap().pulses_fired)
        .collect();
    assert_eq!(fired, vec![1, 2, 3, 4, 5]);
    let uptimes: Vec<u64> = m.shots.iter().map(|s| s.fire.unwrap().uptime_ms).collect();
    assert!(uptimes.windows(2).all(|w| w[0] <= w[1]), "{uptimes:?}");

    // The rig changes when the scope records, not what: each shot's samples equal the
    // unpulsed capture's (same scene, same per-shot noise).
    let (a, b) = (
        read_capture(&pulsed).unwrap(),
        read_capture(&plain).unwrap(),
    );
    assert_eq!(a.shots().len(), 5);
    for (x, y) in a.shots().iter().zip(b.shots()) {
        assert_eq!(x.waveform.volts, y.waveform.volts);
    }
    let replay = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .arg("replay")
        .arg(&pulsed)
        .output()
        .unwrap();
    assert!(replay.status.success(), "{}", stderr(&replay));
}

#[test]
fn the_firmware_refuses_a_pulse_beyond_its_limits_before_anything_is_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    for (extra, says) in [
        (
            &["--pulse-width-ns", "2000"][..],
            "pulse width out of range",
        ),
        // 1 us every 100 us is 1 % duty; the firmware allows 0.1 %.
        (
            &["--pulse-width-ns", "1000", "--pulse-period-ns", "100000"][..],
            "duty cycle above the firmware limit",
        ),
    ] {
        let dir = tmp.path().join("refused");
        let args = [
            &["capture", "--device", "mock::rigol-ds1000z"][..],
            &["--rig", "mock::tprf-rig"],
            extra,
        ]
        .concat();
        let out = tprf(&args, &dir);
        assert_eq!(out.status.code(), Some(1), "{extra:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(says), "{extra:?}: {}", stderr(&out));
        assert!(!dir.join("capture.json").exists(), "a bundle was started");
    }
}

#[test]
fn the_interlock_opening_mid_capture_keeps_every_shot_and_says_why() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("cut");
    let out = tprf(
        &[
            "capture",
            "--device",
            "mock::rigol-ds1000z",
            "--shots",
            "5",
            "--rig",
            "mock::tprf-rig",
            "--rig-fault",
            "interlock-open:3",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    assert!(stderr(&out).contains("interlock open"), "{}", stderr(&out));
    let m = manifest(&dir);
    assert!(!m.complete);
    assert_eq!(m.shots.len(), 3);
    assert!(
        m.interruption
            .as_deref()
            .unwrap()
            .contains("interlock open")
    );
    assert!(m.shots.iter().all(|s| s.fire.is_some()));
    // Every shot taken verifies; the capture is incomplete (exit 5).
    let replay = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .arg("replay")
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(replay.status.code(), Some(5), "{}", stderr(&replay));
}

/// `tprf mock-rig --binary --scope-port 0`: the rig on a pty, the wired scope on a socket.
struct RigAndScope {
    child: Child,
    rig: String,
    scope_port: u16,
}

impl Drop for RigAndScope {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start_rig_and_scope(dir: &Path) -> RigAndScope {
    let port_file = dir.join("scope.port");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .args([
            "mock-rig",
            "--binary",
            "--scope-port",
            "0",
            "--scope-port-file",
        ])
        .arg(&port_file)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start tprf mock-rig");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(line.starts_with("/dev/"), "no terminal path: {line:?}");
    // The port file is written before the terminal's path is printed.
    let scope_port = std::fs::read_to_string(&port_file)
        .expect("the scope's port file")
        .trim()
        .parse()
        .unwrap();
    RigAndScope {
        child,
        rig: format!("ASRL{}::INSTR", line.trim()),
        scope_port,
    }
}

#[test]
fn over_a_pseudo_terminal_and_a_socket_the_rig_triggers_the_scope() {
    let tmp = tempfile::tempdir().unwrap();
    let mock = start_rig_and_scope(tmp.path());
    let scope = format!("TCPIP0::127.0.0.1::{}::SOCKET", mock.scope_port);

    // Nothing fires: a single shot on the wired scope waits in vain.
    let mut c = connect(&scope, &ConnectOptions::default()).expect("connect to the wired scope");
    c.scope.single().unwrap();
    assert!(matches!(
        c.scope.wait_for_trigger(Duration::from_millis(400)),
        Err(ScopeError::TriggerTimeout { .. })
    ));
    drop(c);

    let dir = tmp.path().join("pty");
    let out = tprf(
        &[
            "capture",
            "--device",
            &scope,
            "--rig",
            &mock.rig,
            "--shots",
            "4",
            "--trigger-timeout-s",
            "5",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let m = manifest(&dir);
    assert!(m.complete);
    assert!(m.pulser.as_ref().unwrap().resource.contains("/dev/"));
    let fired: Vec<u64> = m
        .shots
        .iter()
        .map(|s| s.fire.unwrap().pulses_fired)
        .collect();
    // The rig is fresh: its firmware booked one pulse per shot.
    assert_eq!(fired, vec![1, 2, 3, 4]);
}
