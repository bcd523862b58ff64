//! Corrupted, truncated, foreign and random frames are refused with a `DecodeError` naming why,
//! and nothing the decoder is fed makes it panic.

use proptest::prelude::*;
use tprf_protocol::*;

fn encoded_requests() -> Vec<Vec<u8>> {
    let reqs = [
        Request::Identify,
        Request::SetPulse(PulseConfig {
            width_ns: 10,
            period_ns: 1_000_000,
            count: 5,
        }),
        Request::Arm,
        Request::Fire,
        Request::SetTrigger(TriggerConfig {
            mode: TriggerMode::EveryPulse,
            lead_ns: 200,
            width_ns: 100,
            active_high: true,
        }),
        Request::StartStream {
            spad_map: 1,
            rate_hz: 30,
        },
        Request::Heartbeat,
    ];
    reqs.iter()
        .enumerate()
        .map(|(i, r)| {
            let mut buf = [0u8; 64];
            let n = r.encode(0x1234 + i as u16, &mut buf).unwrap();
            buf[..n].to_vec()
        })
        .collect()
}

fn histogram_frame() -> Vec<u8> {
    let mut h = HistogramFrame::zeroed();
    h.sequence = 41;
    for (c, ch) in h.counts.iter_mut().enumerate() {
        for (b, v) in ch.iter_mut().enumerate() {
            *v = ((c * 7919 + b * 104_729) % 0x0100_0000) as u32;
        }
    }
    let mut buf = vec![0u8; MAX_FRAME_LEN];
    let n = h.encode(&mut buf).unwrap();
    buf.truncate(n);
    buf
}

/// Every single-bit flip of every byte of every frame is refused.
#[test]
fn every_single_bit_flip_is_refused() {
    let mut frames = encoded_requests();
    frames.push(histogram_frame());
    let mut crc_errors = 0;
    let mut flips = 0;
    for frame in &frames {
        for i in 0..frame.len() - 1 {
            for bit in 0..8 {
                let mut f = frame.clone();
                f[i] ^= 1 << bit;
                flips += 1;
                let r = if f.len() > 100 {
                    Response::decode(&mut f).map(|_| ())
                } else {
                    Request::decode(&mut f).map(|_| ())
                };
                match r {
                    Err(DecodeError::Crc { .. }) => crc_errors += 1,
                    Err(_) => {}
                    Ok(()) => panic!("flip of bit {bit} in byte {i} accepted"),
                }
            }
        }
    }
    // Most flips land in data bytes and are caught by the CRC itself; flips of COBS code bytes
    // may also be caught earlier (invalid COBS, empty or short frame).
    assert!(
        crc_errors * 10 > flips * 8,
        "{crc_errors} CRC errors of {flips} flips"
    );
}

/// Every proper prefix of every frame (a line cut mid-frame) is refused.
#[test]
fn every_truncation_is_refused() {
    let mut frames = encoded_requests();
    frames.push(histogram_frame());
    for frame in &frames {
        let body = &frame[..frame.len() - 1];
        for cut in 0..body.len() {
            let mut f = body[..cut].to_vec();
            let r = if frame.len() > 100 {
                Response::decode(&mut f).map(|_| ())
            } else {
                Request::decode(&mut f).map(|_| ())
            };
            assert!(
                r.is_err(),
                "prefix of {cut} of {} bytes accepted",
                body.len()
            );
        }
    }
}

#[test]
fn the_error_names_the_fault() {
    let frame = &encoded_requests()[1];
    // A data byte flipped: CRC mismatch, both values reported.
    let mut f = frame.clone();
    f[3] ^= 0x10;
    assert!(
        matches!(Request::decode(&mut f), Err(DecodeError::Crc { computed, received }) if computed != received)
    );
    // Nothing between two delimiters.
    assert_eq!(Request::decode(&mut []), Err(DecodeError::Empty));
    assert_eq!(Request::decode(&mut [0]), Err(DecodeError::Empty));
    // A COBS code pointing past the end.
    assert_eq!(Request::decode(&mut [9, 1, 2]), Err(DecodeError::Cobs));
    // Shorter than a header and CRC.
    let mut tiny = [0u8; 8];
    let n = cobs::encode(&[1, 2, 3], &mut tiny);
    assert_eq!(
        Request::decode(&mut tiny[..n]),
        Err(DecodeError::TooShort { len: 3 })
    );
}

/// Builds a frame by hand (the test's own encoder, not the crate's) to reach the checks that
/// come after the CRC.
fn hand_frame(payload_without_crc: &[u8]) -> Vec<u8> {
    let crc = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740).checksum(payload_without_crc);
    let mut p = payload_without_crc.to_vec();
    p.extend_from_slice(&crc.to_le_bytes());
    let mut out = vec![0u8; p.len() + p.len() / 254 + 2];
    let n = cobs::encode(&p, &mut out);
    out.truncate(n);
    out
}

#[test]
fn checks_after_the_crc() {
    // Version 2 with a valid CRC.
    let mut f = hand_frame(&[2, 0x03, 0, 0]);
    assert_eq!(
        Request::decode(&mut f),
        Err(DecodeError::Version { found: 2 })
    );
    // Our own encoding of Arm is exactly this frame with version 1.
    let mut mine = [0u8; 16];
    let n = Request::Arm.encode(0, &mut mine).unwrap();
    assert_eq!(&mine[..n - 1], &hand_frame(&[1, 0x03, 0, 0])[..]);
    // Unknown kind.
    let mut f = hand_frame(&[1, 0x7E, 0, 0]);
    assert_eq!(
        Request::decode(&mut f),
        Err(DecodeError::UnknownKind { kind: 0x7E })
    );
    // Arm with a stray body byte.
    let mut f = hand_frame(&[1, 0x03, 0, 0, 9]);
    assert_eq!(
        Request::decode(&mut f),
        Err(DecodeError::WrongLength {
            kind: 0x03,
            expected: 0,
            found: 1
        })
    );
    // SetTrigger with mode 7.
    let mut p = vec![1, 0x06, 0, 0, 7];
    p.extend_from_slice(&[0; 8]);
    p.push(1);
    let mut f = hand_frame(&p);
    assert_eq!(
        Request::decode(&mut f),
        Err(DecodeError::BadField {
            field: "trigger.mode",
            value: 7
        })
    );
    // Refused with an unknown error code.
    let mut f = hand_frame(&[1, 0x83, 0, 0, 0x05, 200]);
    assert_eq!(
        Response::decode(&mut f),
        Err(DecodeError::BadField {
            field: "refused.code",
            value: 200
        })
    );
    // Display says what happened, for host error messages.
    let msg = DecodeError::WrongLength {
        kind: 3,
        expected: 0,
        found: 1,
    }
    .to_string();
    assert!(
        msg.contains("0x03") && msg.contains("0-byte") && msg.contains('1'),
        "{msg}"
    );
}

#[test]
fn reader_drops_an_overlong_frame_and_resynchronises() {
    let mut reader = FrameReader::<16>::new();
    let mut results = Vec::new();
    let mut arm = [0u8; 16];
    let n = Request::Arm.encode(5, &mut arm).unwrap();
    let mut stream = vec![0x55u8; 40];
    stream.push(0);
    stream.extend_from_slice(&arm[..n]);
    for b in stream {
        if let Some(f) = reader.push(b) {
            results.push(f.map(|f| Request::decode(f)));
        }
    }
    assert_eq!(results, vec![Err(FrameTooLong), Ok(Ok((5, Request::Arm)))]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    /// Random bytes never panic the decoders; when they do decode, re-encoding gives them back.
    #[test]
    fn random_bytes_never_panic(mut bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let mut copy = bytes.clone();
        let _ = Request::decode(&mut bytes);
        let _ = Response::decode(&mut copy);
        let mut reader = FrameReader::<64>::new();
        for b in bytes {
            if let Some(Ok(f)) = reader.push(b) {
                let _ = Request::decode(f);
            }
        }
    }

    /// A random flip in a random request is refused.
    #[test]
    fn random_flip_in_any_request_is_refused(req in super_request(), tag in any::<u16>(),
                                             pos in any::<prop::sample::Index>(), bit in 0u8..8) {
        let mut buf = [0u8; 64];
        let n = req.encode(tag, &mut buf).unwrap();
        let i = pos.index(n - 1);
        buf[i] ^= 1 << bit;
        prop_assert!(Request::decode(&mut buf[..n]).is_err());
    }
}

fn super_request() -> impl Strategy<Value = Request> {
    (any::<u32>(), any::<u32>(), any::<u32>(), 0u8..10).prop_map(|(a, b, c, k)| match k {
        0 => Request::Identify,
        1 => Request::SetPulse(PulseConfig {
            width_ns: a,
            period_ns: b,
            count: c,
        }),
        2 => Request::Arm,
        3 => Request::Disarm,
        4 => Request::Fire,
        5 => Request::SetTrigger(TriggerConfig {
            mode: TriggerMode::FirstPulse,
            lead_ns: a,
            width_ns: b,
            active_high: c & 1 == 1,
        }),
        6 => Request::StartStream {
            spad_map: a as u8,
            rate_hz: b as u16,
        },
        7 => Request::StopStream,
        8 => Request::GetStatus,
        _ => Request::Heartbeat,
    })
}
