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
