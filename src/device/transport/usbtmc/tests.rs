//! The USBTMC host code against the emulated device: framing, packet boundaries, the quirks
//! of real instruments, tags, timeouts with abort and clear, and the USB488 extras.

use super::control;
use super::*;
use crate::test_support::emulated_usbtmc::{EmulatedConfig, EmulatedUsbtmc};
use crate::test_support::scripted::ScriptedInstrument;
use std::fmt::Write as _;

type Link = UsbtmcTransport<EmulatedUsbtmc<ScriptedInstrument>>;

fn link(config: EmulatedConfig) -> Link {
    UsbtmcTransport::open(
        EmulatedUsbtmc::new(ScriptedInstrument::new(), config),
        "USB0::0x1AB1::0x04CE::EMULATED::INSTR",
        Duration::from_secs(1),
    )
    .expect("open the emulated device")
}

fn queue(link: &mut Link, reply: &[u8]) {
    link.backend_mut()
        .instrument_mut()
        .queue_reply(reply.to_vec());
}

/// A reply whose bytes all differ from their neighbours, so a lost or doubled byte shows.
fn pattern(len: usize) -> Vec<u8> {
    (0..len).map(|i| (i * 7 + i / 251) as u8).collect()
}

#[test]
fn open_clears_the_device_and_reads_capabilities() {
    let link = link(EmulatedConfig::default());
    let log = link.backend().log();
    assert_eq!(
        log.control_requests,
        [
            control::INITIATE_CLEAR,
            control::CHECK_CLEAR_STATUS,
            control::GET_CAPABILITIES
        ]
    );
    assert_eq!(log.clear_halts, 1);
    let caps = link.capabilities().expect("capabilities");
    assert!(caps.scpi && caps.trigger);
    assert_eq!(caps.usbtmc_version, 0x0100);
}

#[test]
fn query_is_one_message_with_eom_and_the_reply_comes_back() {
    let mut link = link(EmulatedConfig::default());
    queue(
        &mut link,
        b"RIGOL TECHNOLOGIES,DS1054Z,DS1ZA000000,00.04.04\n",
    );
    // Three write calls, as `write!` makes: still one USBTMC message.
    let mut command = String::new();
    write!(command, "*IDN?").unwrap();
    link.write_all(command.as_bytes()).unwrap();
    link.write_all(b"\n").unwrap();
    let mut reply = vec![0u8; 256];
    let n = link.read(&mut reply).unwrap();
    assert_eq!(
        &reply[..n],
        b"RIGOL TECHNOLOGIES,DS1054Z,DS1ZA000000,00.04.04\n"
    );
    assert!(link.reply_ended_message());
    let log = link.backend().log();
    assert_eq!(log.commands, 1);
    assert_eq!(log.commands_with_eom, 1);
    assert_eq!(link.backend().instrument().received, b"*IDN?\n");
}

#[test]
fn command_without_newline_goes_out_on_flush() {
    let mut link = link(EmulatedConfig::default());
    link.write_all(b":STOP").unwrap();
    assert_eq!(link.backend().log().commands, 0);
    link.flush().unwrap();
    assert_eq!(link.backend().log().commands_with_eom, 1);
    assert_eq!(link.backend().instrument().received, b":STOP");
}

#[test]
fn replies_survive_every_packet_boundary_and_quirk() {
    for max_packet_size in [64usize, 512] {
        for (split_header, no_short_packet) in
            [(false, false), (true, false), (false, true), (true, true)]
        {
            let config = EmulatedConfig {
                max_packet_size,
                split_header,
                no_short_packet,
                ..EmulatedConfig::default()
            };
            let mut link = link(config);
            // Lengths around packet edges: header+payload exactly one packet, one byte more,
            // one less, several packets, and a large block.
            let edges = [
                max_packet_size - HEADER_LEN,
                max_packet_size - HEADER_LEN - 1,
                max_packet_size - HEADER_LEN + 1,
                max_packet_size,
                3 * max_packet_size - HEADER_LEN,
                1,
                2,
                3,
                100_003,
            ];
            for len in edges {
                let expected = pattern(len);
                queue(&mut link, &expected);
                link.write_all(b":WAV:DATA?\n").unwrap();
                let got = link.read_message(1 << 24).unwrap_or_else(|e| {
                    panic!("len {len}, packet {max_packet_size}, split {split_header}, no short {no_short_packet}: {e}")
                });
                assert_eq!(
                    got.len(),
                    expected.len(),
                    "len {len}, packet {max_packet_size}, split {split_header}, no short {no_short_packet}"
                );
                assert!(got == expected, "bytes differ at len {len}");
            }
        }
    }
}

#[test]
fn a_reply_larger_than_one_transfer_takes_several_and_eom_marks_the_end() {
    let mut link = link(EmulatedConfig {
        max_packet_size: 64,
        ..EmulatedConfig::default()
    });
    link.set_max_transfer_size(1000);
    let expected = pattern(5000);
    queue(&mut link, &expected);
    link.write_all(b":WAV:DATA?\n").unwrap();
    let mut first = vec![0u8; 4096];
    let n = link.read(&mut first).unwrap();
    assert_eq!(n, 1000, "a read ends at a transfer boundary");
    assert!(!link.reply_ended_message());
    let rest = link.read_message(1 << 20).unwrap();
    assert!(link.reply_ended_message());
    let mut all = first[..n].to_vec();
    all.extend_from_slice(&rest);
    assert!(all == expected);
    // One command, five requests (1000 bytes each).
    let requests = link.backend().log().tags.len() - 1;
    assert_eq!(requests, 5);
}

#[test]
fn tags_run_1_to_255_and_wrap_past_zero() {
    let mut link = link(EmulatedConfig::default());
    for i in 0..140 {
        let reply = format!("{i}\n");
        queue(&mut link, reply.as_bytes());
        link.write_all(b"*OPC?\n").unwrap();
        let got = link.read_message(64).unwrap();
        assert_eq!(got, reply.as_bytes());
    }
    let tags = &link.backend().log().tags;
    assert_eq!(tags.len(), 280);
    let expected: Vec<u8> = (0..280).map(|i| (i % 255 + 1) as u8).collect();
    assert_eq!(tags, &expected);
}

#[test]
fn silent_device_times_out_then_is_aborted_and_cleared() {
    let mut link = link(EmulatedConfig::default());
    link.write_all(b":TRIG:STAT?\n").unwrap();
    let err = link.read(&mut [0u8; 64]).unwrap_err();
    assert_eq!(err.kind(), io::ErrorKind::TimedOut);
    let message = err.to_string();
    assert!(
        message.contains("EMULATED::INSTR: read timed out after 1 s"),
        "{message}"
    );
    assert!(
        message.contains("aborted and the device cleared"),
        "{message}"
    );
    let log = link.backend().log();
    assert_eq!(
        log.control_requests[3..],
        [
            control::INITIATE_ABORT_BULK_IN,
            control::CHECK_ABORT_BULK_IN_STATUS,
            control::INITIATE_CLEAR,
            control::CHECK_CLEAR_STATUS
        ]
    );
    // The link is usable afterwards.
    queue(&mut link, b"TD\n");
    link.write_all(b":TRIG:STAT?\n").unwrap();
    assert_eq!(link.read_message(64).unwrap(), b"TD\n");
}

#[test]
fn trigger_and_status_byte() {
    let mut link = link(EmulatedConfig::default());
    link.trigger().unwrap();
    assert_eq!(link.backend().log().triggers, 1);
    assert_eq!(link.read_status_byte().unwrap(), 0);
}

#[test]
fn zero_timeout_is_refused() {
    let mut link = link(EmulatedConfig::default());
    assert_eq!(
        link.set_timeout(Duration::ZERO).unwrap_err().kind(),
        io::ErrorKind::InvalidInput
    );
    assert_eq!(link.timeout(), Duration::from_secs(1));
}

#[test]
fn clear_forgets_a_reply_not_yet_read() {
    let mut link = link(EmulatedConfig {
        max_packet_size: 64,
        ..EmulatedConfig::default()
    });
    link.set_max_transfer_size(64);
    queue(&mut link, &pattern(500));
    link.write_all(b":WAV:DATA?\n").unwrap();
    let mut part = [0u8; 10];
    link.read_exact(&mut part).unwrap();
    link.clear().unwrap();
    assert!(link.reply_ended_message());
}
