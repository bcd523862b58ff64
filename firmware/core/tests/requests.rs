//! The byte path from the host: each malformed frame is answered with the refusal code that
//! names its fault (tag 0, since its tag cannot be trusted), valid requests are answered with
//! their own tag, and a refusal never changes the firmware's state.

mod common;

use tprf_protocol::{ErrorCode, FrameReader, PROTOCOL_VERSION, Request, Response};

fn hand_frame(payload_without_crc: &[u8]) -> Vec<u8> {
    let crc = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740).checksum(payload_without_crc);
    let mut p = payload_without_crc.to_vec();
    p.extend_from_slice(&crc.to_le_bytes());
    let mut out = vec![0u8; p.len() + p.len() / 254 + 2];
    let n = cobs::encode(&p, &mut out);
    out.truncate(n);
    out.push(0);
    out
}

fn replies(r: &mut common::Rig, bytes: &[u8]) -> Vec<(u16, Response)> {
    r.fw.receive(bytes, 1_000);
    let mut out = Vec::new();
    r.fw.transmit(&mut |b: &[u8]| {
        out.extend_from_slice(b);
        b.len()
    });
    let mut reader = FrameReader::<256>::new();
    out.iter()
        .filter_map(|&b| {
            reader
                .push(b)
                .map(|f| Response::decode(f.unwrap()).unwrap())
        })
        .collect()
}

#[test]
fn each_fault_has_its_code() {
    let mut r = common::rig();
    let refused = |of, code| vec![(0u16, Response::Refused { of, code })];
    // Another protocol version, CRC valid.
    let f = hand_frame(&[PROTOCOL_VERSION + 1, 0x03, 7, 0]);
    assert_eq!(
        replies(&mut r, &f),
        refused(0, ErrorCode::UnsupportedVersion)
    );
    // A kind no request has, and a response's kind sent as a request.
    for kind in [0x42, 0x82] {
        let f = hand_frame(&[PROTOCOL_VERSION, kind, 7, 0]);
        assert_eq!(
            replies(&mut r, &f),
            refused(kind, ErrorCode::UnknownRequest)
        );
    }
    // Arm with a body byte it does not have.
    let f = hand_frame(&[PROTOCOL_VERSION, 0x03, 7, 0, 1]);
    assert_eq!(replies(&mut r, &f), refused(0, ErrorCode::BadFrame));
    // A corrupted byte (CRC mismatch) and a frame longer than any request.
    let mut f = hand_frame(&[PROTOCOL_VERSION, 0x03, 7, 0]);
    f[2] ^= 0x10;
    assert_eq!(replies(&mut r, &f), refused(0, ErrorCode::BadFrame));
    let mut long = vec![0x01; 200];
    long.push(0);
    assert_eq!(replies(&mut r, &long), refused(0, ErrorCode::BadFrame));
    assert!(!r.fw.is_armed(), "none of those armed anything");
    assert_eq!(r.fw.status().last_error, Some(ErrorCode::BadFrame));
}

#[test]
fn valid_requests_are_answered_with_their_tag() {
    let mut r = common::rig();
    let mut bytes = Vec::new();
    for (tag, req) in [
        (0x1234u16, Request::Arm),
        (0xBEEF, Request::Disarm),
        (7, Request::Heartbeat),
    ] {
        let mut buf = [0u8; 64];
        let n = req.encode(tag, &mut buf).unwrap();
        bytes.extend_from_slice(&buf[..n]);
    }
    let got = replies(&mut r, &bytes);
    assert_eq!(
        got,
        vec![
            (0x1234, Response::Ack { of: 0x03 }),
            (0xBEEF, Response::Ack { of: 0x04 }),
            (7, Response::Ack { of: 0x0A }),
        ]
    );
}
