//! `tprf devices --lan` on loopback only: a running `tprf mock-scope` with VXI-11 (its
//! portmapper on UDP too), HiSLIP and its DNS-SD responder is found both ways, each entry with
//! the resource that opens it and the identity asked through that protocol; UDP listeners that
//! stay silent or answer garbage are not listed, and the scan ends within its bound.

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

/// A mock scope serving every LAN protocol, its ports read from its stdout.
struct LanMock {
    child: Child,
    raw: u16,
    portmapper: u16,
    core: u16,
    hislip: u16,
    mdns: u16,
}

impl LanMock {
    fn start() -> LanMock {
        let mut child = tprf()
            .args(["mock-scope", "--listen", "127.0.0.1:0", "--vxi11-port", "0"])
            .args(["--hislip-port", "0", "--mdns-port", "0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut next = || lines.next().unwrap().unwrap();
        let raw = next().trim().parse().unwrap();
        let vxi: Vec<u16> = next()
            .strip_prefix("vxi11 ")
            .unwrap()
            .split(' ')
            .map(|p| p.parse().unwrap())
            .collect();
        let hislip = next().strip_prefix("hislip ").unwrap().parse().unwrap();
        let mdns = next().strip_prefix("mdns ").unwrap().parse().unwrap();
        LanMock {
            child,
            raw,
            portmapper: vxi[0],
            core: vxi[1],
            hislip,
            mdns,
        }
    }
}

impl Drop for LanMock {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn scan(portmapper: u16, mdns: u16, json: bool) -> (std::process::Output, Duration) {
    let began = Instant::now();
    let mut command = tprf();
    command.args(["devices", "--lan", "127.0.0.1", "--lan-timeout", "1"]);
    command.args(["--lan-portmapper-port", &portmapper.to_string()]);
    command.args(["--lan-mdns", &format!("127.0.0.1:{mdns}")]);
    if json {
        command.arg("--json");
    }
    let output = command.output().unwrap();
    (output, began.elapsed())
}

#[test]
fn a_mock_scope_is_found_by_portmapper_broadcast_and_dns_sd_and_identified() {
    let mock = LanMock::start();
    let (output, took) = scan(mock.portmapper, mock.mdns, true);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let doc: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let found = doc["lan"]["instruments"].as_array().unwrap();
    let entry = |found_by: &str| {
        found
            .iter()
            .find(|i| i["found_by"] == found_by)
            .unwrap_or_else(|| panic!("nothing found by {found_by}: {found:#?}"))
    };
    let expected = [
        (
            "VXI-11 portmapper",
            mock.core,
            format!("TCPIP0::127.0.0.1,{}::inst0::INSTR", mock.core),
        ),
        (
            "_vxi-11._tcp",
            mock.portmapper,
            format!("TCPIP0::127.0.0.1,{}::inst0::INSTR", mock.core),
        ),
        (
            "_scpi-raw._tcp",
            mock.raw,
            format!("TCPIP0::127.0.0.1::{}::SOCKET", mock.raw),
        ),
        (
            "_hislip._tcp",
            mock.hislip,
            format!("TCPIP0::127.0.0.1::hislip0,{}::INSTR", mock.hislip),
        ),
    ];
    for (found_by, port, resource) in &expected {
        let e = entry(found_by);
        assert_eq!(e["address"], "127.0.0.1", "{e}");
        assert_eq!(e["port"], *port, "{e}");
        assert_eq!(e["resource"], resource.as_str(), "{e}");
        // The identity came through the protocol the entry names.
        let identity = e["identity"].as_str().unwrap_or_else(|| panic!("{e}"));
        assert!(identity.starts_with("RIGOL TECHNOLOGIES,DS1054Z,"), "{e}");
        if *found_by != "VXI-11 portmapper" {
            assert_eq!(e["name"], "tprf mock DS1054Z", "{e}");
        }
    }
    assert_eq!(found.len(), expected.len(), "{found:#?}");
    // The mock has no web page, so it does not advertise _lxi._tcp; nothing failed to send.
    assert!(doc["lan"]["problems"].as_array().unwrap().is_empty());
    assert!(took < Duration::from_secs(8), "the scan took {took:?}");

    let (text, _) = scan(mock.portmapper, mock.mdns, false);
    let stdout = String::from_utf8_lossy(&text.stdout);
    let line = stdout
        .lines()
        .find(|l| {
            l.starts_with(&format!(
                "  TCPIP0::127.0.0.1::hislip0,{}::INSTR",
                mock.hislip
            ))
        })
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(line.contains("RIGOL TECHNOLOGIES,DS1054Z"), "{line}");
}

#[test]
fn silent_and_garbage_answering_udp_listeners_are_not_listed_and_the_scan_is_bounded() {
    let silent = UdpSocket::bind("127.0.0.1:0").unwrap();
    let babbler = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (silent_port, babbler_port) = (
        silent.local_addr().unwrap().port(),
        babbler.local_addr().unwrap().port(),
    );
    // Answers every datagram with a burst of junk: short, RPC-looking with the wrong
    // transaction, DNS-looking with counts beyond its bytes.
    babbler
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let answering = std::thread::spawn(move || {
        let until = Instant::now() + Duration::from_secs(15);
        let mut buffer = [0u8; 2048];
        let mut answered = 0;
        while Instant::now() < until && answered < 2 {
            if let Ok((n, from)) = babbler.recv_from(&mut buffer) {
                let mut wrong_xid = buffer[..n].to_vec();
                wrong_xid[0] ^= 0xFF;
                wrong_xid[7] = 1;
                for junk in [
                    vec![0u8; 3],
                    wrong_xid,
                    vec![
                        buffer[0], buffer[1], 0x84, 0, 0xFF, 0xFF, 0xFF, 0xFF, 0, 0, 0, 0,
                    ],
                    vec![0xC0; 600],
                ] {
                    let _ = babbler.send_to(&junk, from);
                }
                answered += 1;
            }
        }
        answered
    });
    let (output, took) = scan(silent_port, babbler_port, true);
    let (portmapper_babble, _) = scan(babbler_port, silent_port, true);
    let answered = answering.join().unwrap();
    drop(silent);
    assert_eq!(answered, 2, "the babbler saw both questions");
    for out in [&output, &portmapper_babble] {
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(doc["lan"]["instruments"], serde_json::json!([]), "{doc}");
    }
    // The questions wait 1 s, side by side; nothing was found to identify.
    assert!(took < Duration::from_secs(4), "the scan took {took:?}");
}
