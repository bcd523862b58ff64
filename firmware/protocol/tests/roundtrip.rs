//! Every request and response survives encode -> decode unchanged (proptest over all fields),
//! through the stream splitter as well as directly, in buffers of exactly MAX_FRAME_LEN.

use proptest::prelude::*;
use tprf_protocol::*;

fn pulse() -> impl Strategy<Value = PulseConfig> {
    (any::<u32>(), any::<u32>(), any::<u32>()).prop_map(|(width_ns, period_ns, count)| {
        PulseConfig {
            width_ns,
            period_ns,
            count,
        }
    })
}

fn trigger() -> impl Strategy<Value = TriggerConfig> {
    (
        prop_oneof![
            Just(TriggerMode::Off),
            Just(TriggerMode::EveryPulse),
            Just(TriggerMode::FirstPulse)
        ],
        any::<u32>(),
        any::<u32>(),
        any::<bool>(),
    )
        .prop_map(|(mode, lead_ns, width_ns, active_high)| TriggerConfig {
            mode,
            lead_ns,
            width_ns,
            active_high,
        })
}

pub fn request() -> impl Strategy<Value = Request> {
    prop_oneof![
        Just(Request::Identify),
        pulse().prop_map(Request::SetPulse),
        Just(Request::Arm),
        Just(Request::Disarm),
        Just(Request::Fire),
        trigger().prop_map(Request::SetTrigger),
        (any::<u8>(), any::<u16>())
            .prop_map(|(spad_map, rate_hz)| Request::StartStream { spad_map, rate_hz }),
        Just(Request::StopStream),
        Just(Request::GetStatus),
        Just(Request::Heartbeat),
    ]
}

fn error_code() -> impl Strategy<Value = ErrorCode> {
    proptest::sample::select(ErrorCode::ALL.to_vec())
}

fn limits() -> impl Strategy<Value = SafetyLimits> {
    proptest::array::uniform6(any::<u32>()).prop_map(|v| SafetyLimits {
        max_duty_ppm: v[0],
        max_rate_hz: v[1],
        min_width_ns: v[2],
        max_width_ns: v[3],
        max_count: v[4],
        heartbeat_timeout_ms: v[5],
    })
}

fn identity() -> impl Strategy<Value = Identity> {
    (
        any::<u8>(),
        any::<[u8; 3]>(),
        prop_oneof![Just(BoardKind::Simulated), Just(BoardKind::Rp2040Pico)],
        any::<u8>(),
        any::<u64>(),
        limits(),
    )
        .prop_map(
            |(protocol_version, firmware_version, board, caps, serial, limits)| Identity {
                protocol_version,
                firmware_version,
                board,
                capabilities: Capabilities(caps),
                serial,
                limits,
            },
        )
}

fn status() -> impl Strategy<Value = Status> {
    (
        any::<[bool; 4]>(),
        any::<u64>(),
        any::<u32>(),
        any::<u32>(),
        proptest::option::of(error_code()),
        any::<u64>(),
    )
        .prop_map(
            |(flags, pulses_fired, frames_produced, frames_dropped, last_error, up)| Status {
                armed: flags[0],
                interlock_closed: flags[1],
                firing: flags[2],
                streaming: flags[3],
                pulses_fired,
                frames_produced,
                frames_dropped,
                last_error,
                uptime_ms: up,
            },
        )
}

fn histogram() -> impl Strategy<Value = HistogramFrame> {
    (
        any::<u8>(),
        any::<u32>(),
        any::<u64>(),
        // Mostly small counts (many zero bytes, the COBS worst-ish case) and some full-range ones.
        proptest::collection::vec(prop_oneof![0u32..4, any::<u32>()], CHANNELS * BINS),
    )
        .prop_map(|(sensor_id, sequence, timestamp_us, flat)| {
            let mut h = HistogramFrame::zeroed();
            h.sensor_id = sensor_id;
            h.sequence = sequence;
            h.timestamp_us = timestamp_us;
            for (i, c) in flat.into_iter().enumerate() {
                h.counts[i / BINS][i % BINS] = c;
            }
            h
        })
}

pub fn response() -> impl Strategy<Value = Response> {
    prop_oneof![
        identity().prop_map(Response::Identity),
        any::<u8>().prop_map(|of| Response::Ack { of }),
        (any::<u8>(), error_code()).prop_map(|(of, code)| Response::Refused { of, code }),
        status().prop_map(Response::Status),
        histogram().prop_map(Response::Histogram),
    ]
}

proptest! {
    #[test]
    fn request_round_trip(req in request(), tag in any::<u16>()) {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = req.encode(tag, &mut buf).unwrap();
        // One delimiter, at the end: the frame cannot be split by the stream reader.
        prop_assert_eq!(buf[n - 1], 0);
        prop_assert!(!buf[..n - 1].contains(&0));
        let (t, back) = Request::decode(&mut buf[..n]).unwrap();
        prop_assert_eq!(t, tag);
        prop_assert_eq!(back, req);
    }

    #[test]
    fn response_round_trip(resp in response(), tag in any::<u16>()) {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = resp.encode(tag, &mut buf).unwrap();
        prop_assert_eq!(buf[n - 1], 0);
        prop_assert!(!buf[..n - 1].contains(&0));
        let (t, back) = Response::decode(&mut buf[..n]).unwrap();
        let expected_tag = if matches!(resp, Response::Histogram(_)) { 0 } else { tag };
        prop_assert_eq!(t, expected_tag);
        prop_assert_eq!(back, resp);
    }

    /// Several frames back to back, preceded by line noise, come out of the stream reader whole
    /// and in order (the noise yields at most one refused frame before the first delimiter).
    #[test]
    fn stream_of_requests(reqs in proptest::collection::vec(request(), 1..8),
                          noise in proptest::collection::vec(1u8..=255, 0..20)) {
        let mut stream = Vec::new();
        stream.extend_from_slice(&noise);
        stream.push(0);
        for (i, r) in reqs.iter().enumerate() {
            let mut buf = [0u8; 64];
            let n = r.encode(i as u16, &mut buf).unwrap();
            stream.extend_from_slice(&buf[..n]);
        }
        let mut reader = FrameReader::<64>::new();
        let mut got = Vec::new();
        let mut refused = 0;
        for b in stream {
            if let Some(frame) = reader.push(b) {
                match Request::decode(frame.unwrap()) {
                    Ok(x) => got.push(x),
                    Err(_) => refused += 1,
                }
            }
        }
        prop_assert!(refused <= 1);
        let want: Vec<_> = reqs.iter().copied().enumerate().map(|(i, r)| (i as u16, r)).collect();
        prop_assert_eq!(got, want);
    }
}

#[test]
fn max_frame_len_holds_the_worst_histogram() {
    // All-0xFF counts: no zero byte, so COBS adds its maximum overhead (one byte per 254).
    let mut h = HistogramFrame::zeroed();
    h.sensor_id = 0xFF;
    h.sequence = u32::MAX;
    h.timestamp_us = u64::MAX;
    h.counts = [[u32::MAX; BINS]; CHANNELS];
    let mut buf = vec![0u8; MAX_FRAME_LEN];
    let n = h.encode(&mut buf).unwrap();
    assert!(n <= MAX_FRAME_LEN, "{n} > {MAX_FRAME_LEN}");
    // 5133-byte body, 6 bytes of header and CRC, ceil(5139/254) = 21 COBS codes, 1 delimiter.
    assert_eq!(n, 5133 + 6 + 21 + 1);
}

#[test]
fn short_buffer_is_an_error_not_a_panic() {
    let h = HistogramFrame::zeroed();
    let mut buf = [0u8; 100];
    let err = h.encode(&mut buf).unwrap_err();
    assert_eq!(err.available, 100);
    assert_eq!(err.needed, MAX_FRAME_LEN);
    let mut small = [0u8; 4];
    assert!(Request::Arm.encode(1, &mut small).is_err());
}

#[test]
fn request_and_response_kinds_do_not_overlap() {
    // A response decoded as a request (a host talking to itself over a loopback) is refused.
    let mut buf = [0u8; 64];
    let n = Response::Ack { of: 3 }.encode(7, &mut buf).unwrap();
    assert_eq!(
        Request::decode(&mut buf[..n]),
        Err(DecodeError::UnknownKind { kind: 0x82 })
    );
    let n = Request::Arm.encode(7, &mut buf).unwrap();
    assert!(matches!(
        Response::decode(&mut buf[..n]),
        Err(DecodeError::UnknownKind { kind: 0x03 })
    ));
}
