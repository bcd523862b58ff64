//! `tprf devices` on this machine (no instruments attached): it must succeed, say what it
//! found or why it could not look, and list the simulated instruments.

use std::process::Command;

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

const MOCKS: [&str; 4] = [
    "mock::rigol-ds1000z",
    "mock::siglent-sds",
    "mock::keysight-infiniivision",
    "mock::tektronix",
];

#[test]
fn devices_lists_each_kind_and_the_mocks() {
    let output = tprf().arg("devices").output().unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let sections: Vec<&str> = stdout.lines().filter(|l| !l.starts_with(' ')).collect();
    assert_eq!(
        sections,
        [
            "USB instruments:",
            "Serial ports:",
            "SCPI sockets answering on this machine (loopback, ports 4000, 5025, 5555):",
            "Simulated instruments:"
        ],
        "{stdout}"
    );
    // Under each heading: at least one line, either an entry or a "no ... found" sentence.
    let usb_block: Vec<&str> = stdout
        .lines()
        .skip_while(|l| *l != "USB instruments:")
        .skip(1)
        .take_while(|l| l.starts_with(' '))
        .collect();
    assert!(
        usb_block
            .iter()
            .any(|l| l.contains("no USB instruments found") || l.trim_start().starts_with("USB")),
        "{stdout}"
    );
    for mock in MOCKS {
        assert!(stdout.contains(mock), "{mock} missing from\n{stdout}");
    }
}

#[test]
fn devices_json_is_machine_readable() {
    let output = tprf().args(["devices", "--json"]).output().unwrap();
    assert!(output.status.success());
    let value: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let mocks: Vec<&str> = value["mock"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["resource"].as_str().unwrap())
        .collect();
    assert_eq!(mocks, MOCKS);
    assert!(value["usb"].is_array() || value["usb"]["error"].is_string());
    assert!(value["serial"].is_array() || value["serial"]["error"].is_string());
}

#[test]
fn an_unknown_mock_is_refused_with_the_names_devices_lists() {
    let output = tprf().args(["devices", "--json"]).output().unwrap();
    let value: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let listed: Vec<String> = value["mock"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["resource"].as_str().unwrap().to_string())
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let output = tprf()
        .args(["capture", "--device", "mock::nosuch", "--shots", "1", "-o"])
        .arg(dir.path().join("never"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    let hint = stderr
        .split_once("; use ")
        .unwrap_or_else(|| panic!("no hint in {stderr:?}"))
        .1
        .trim();
    // The hint lists the same names `tprf devices` does, each whole, in the same order.
    let hinted: Vec<&str> = hint
        .split([',', ' '])
        .filter(|w| w.starts_with("mock::"))
        .collect();
    assert_eq!(hinted, listed, "{stderr}");
}

#[test]
fn a_running_mock_scope_is_listed_and_a_silent_listener_is_not() {
    use std::time::{Duration, Instant};
    let dir = tempfile::tempdir().unwrap();
    let mut mock = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .args([
            "mock-scope",
            "--listen",
            "127.0.0.1:0",
            "--port-file",
            "port",
        ])
        .current_dir(dir.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let port_file = dir.path().join("port");
    let started = Instant::now();
    while !port_file.exists() && started.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let port = std::fs::read_to_string(&port_file)
        .unwrap()
        .trim()
        .to_string();
    // A listener that accepts and never answers: given up on, not listed.
    let silent = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let silent_port = silent.local_addr().unwrap().port().to_string();
    // Its one connection (from the first `devices`) is held open, unanswered, until the end.
    // (Polled, so a run that never connects cannot hang the test.)
    silent.set_nonblocking(true).unwrap();
    let holder = std::thread::spawn(move || {
        let until = Instant::now() + Duration::from_secs(15);
        let mut held = None;
        while held.is_none() && Instant::now() < until {
            match silent.accept() {
                Ok(connection) => held = Some(connection),
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
        std::thread::sleep(Duration::from_secs(2));
        drop(held);
    });
    let began = Instant::now();
    let output = tprf()
        .args([
            "devices",
            "--probe-port",
            &port,
            "--probe-port",
            &silent_port,
        ])
        .output()
        .unwrap();
    let took = began.elapsed();
    let json = tprf()
        .args(["devices", "--json", "--probe-port", &port])
        .output()
        .unwrap();
    let _ = mock.kill();
    let _ = mock.wait();
    let _ = holder.join();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{stdout}");
    let line = stdout
        .lines()
        .find(|l| l.contains(&format!("TCPIP0::127.0.0.1::{port}::SOCKET")))
        .unwrap_or_else(|| panic!("the mock on {port} is not listed:\n{stdout}"));
    assert!(line.to_ascii_uppercase().contains("RIGOL"), "{line}");
    assert!(!stdout.contains(&format!("::{silent_port}::")), "{stdout}");
    assert!(took < Duration::from_secs(10), "devices took {took:?}");
    let value: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let listed: Vec<&str> = value["local_scpi_sockets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["resource"].as_str().unwrap())
        .collect();
    assert!(
        listed.contains(&format!("TCPIP0::127.0.0.1::{port}::SOCKET").as_str()),
        "{listed:?}"
    );
}
