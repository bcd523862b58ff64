//! The mock rig end to end in process: protocol bytes in, the real core and TMF882x driver
//! against the simulated sensor, protocol bytes out. Image download through the bootloader,
//! histogram frames bit-identical to what the simulated sensor measured, drops on a slow link
//! visible as sequence gaps, the safety rules through the byte interface, and a rig without a
//! sensor.

use tprf_firmware_sim::{HistogramSource, MockRig, SyntheticPeak};
use tprf_protocol::{
    BINS, CHANNELS, Capabilities, ErrorCode, FrameReader, MAX_FRAME_LEN, PulseConfig, Request,
    Response,
};

const MS: u64 = 1_000_000;

fn request(r: Request, tag: u16) -> Vec<u8> {
    let mut buf = [0u8; 64];
    let n = r.encode(tag, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn decode_all(bytes: &[u8]) -> Vec<(u16, Response)> {
    let mut reader = FrameReader::<MAX_FRAME_LEN>::new();
    bytes
        .iter()
        .filter_map(|&b| {
            reader
                .push(b)
                .map(|f| Response::decode(f.expect("fits")).expect("valid frame"))
        })
        .collect()
}

/// Sends one request and returns the reply to it (by tag).
fn ask<H: HistogramSource>(rig: &mut MockRig<H>, r: Request, tag: u16) -> Response {
    rig.write(&request(r, tag));
    let out = rig.step(0);
    decode_all(&out)
        .into_iter()
        .find(|(t, _)| *t == tag)
        .map(|(_, r)| r)
        .expect("a reply")
}

fn expected(k: u32) -> [[u32; BINS]; CHANNELS] {
    let mut h = [[0; BINS]; CHANNELS];
    SyntheticPeak.histogram(k, &mut h);
    // The sensor's counts are 24-bit.
    for c in h.iter_mut().flatten() {
        *c &= 0xFF_FFFF;
    }
    h
}

#[test]
fn the_image_is_downloaded_through_the_bootloader() {
    let image: Vec<u8> = (0..300u32).map(|i| (i * 31 + 7) as u8).collect();
    let mut rig = MockRig::new(Some((SyntheticPeak, false)), Some(&image), 0x0100);
    let sensor = rig
        .sensor()
        .expect("the application started after the download");
    let got = &sensor.bus_mut().downloaded;
    assert_eq!(
        got.iter().map(|(_, d)| d.len()).collect::<Vec<_>>(),
        vec![128, 128, 44]
    );
    assert_eq!(
        got.iter().map(|(a, _)| *a).collect::<Vec<_>>(),
        vec![0x0100, 0x0180, 0x0200]
    );
    assert_eq!(
        got.iter().flat_map(|(_, d)| d.clone()).collect::<Vec<_>>(),
        image
    );
    // Without an image a sensor in its bootloader cannot be brought up: no sensor.
    let mut rig = MockRig::new(Some((SyntheticPeak, false)), None, 0);
    assert!(rig.sensor().is_none());
    match ask(&mut rig, Request::Identify, 1) {
        Response::Identity(id) => assert!(!id.capabilities.sensor()),
        other => panic!("{other:?}"),
    }
}

#[test]
fn streamed_frames_are_what_the_sensor_measured() {
    let mut rig = MockRig::new(Some((SyntheticPeak, true)), None, 0);
    match ask(&mut rig, Request::Identify, 1) {
        Response::Identity(id) => assert_eq!(
            id.capabilities.0,
            Capabilities::PULSER | Capabilities::SENSOR
        ),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        ask(
            &mut rig,
            Request::StartStream {
                spad_map: 1,
                rate_hz: 5
            },
            2
        ),
        Response::Ack { of: 0x07 }
    );
    let config = rig.sensor().unwrap().bus_mut().config;
    assert_eq!(
        (
            config.period_ms,
            config.kilo_iterations,
            config.spad_map,
            config.hist_dump
        ),
        (200, 537, 1, 1)
    );
    let mut out = Vec::new();
    while rig.clock.now() < 2_190 * MS {
        out.extend(rig.step(100_000));
    }
    let frames: Vec<_> = decode_all(&out)
        .into_iter()
        .filter_map(|(_, r)| match r {
            Response::Histogram(h) => Some(h),
            _ => None,
        })
        .collect();
    // Measurements start every 200 ms after the start command (a few ms into the run); reading
    // one takes about 100 ms of bus time at 400 kHz: 10 complete by 2.19 s, the 11th not begun.
    assert_eq!(frames.len(), 10);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.sequence, k as u32);
        assert!(
            f.counts == expected(k as u32),
            "frame {k} differs from measurement {k}"
        );
    }
    assert!(
        frames
            .windows(2)
            .all(|w| w[1].timestamp_us > w[0].timestamp_us)
    );
    let overrun = rig.sensor().unwrap().bus_mut().measurements_overrun;
    assert_eq!(overrun, 0);
    match ask(&mut rig, Request::GetStatus, 3) {
        Response::Status(s) => assert_eq!(
            (s.frames_produced, s.frames_dropped, s.streaming),
            (10, 0, true)
        ),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        ask(&mut rig, Request::StopStream, 4),
        Response::Ack { of: 0x08 }
    );
    assert!(!rig.sensor().unwrap().bus_mut().is_measuring());
}

#[test]
fn a_slow_link_drops_frames_the_host_can_count() {
    let mut rig = MockRig::new(Some((SyntheticPeak, true)), None, 0);
    ask(
        &mut rig,
        Request::StartStream {
            spad_map: 1,
            rate_hz: 5,
        },
        1,
    );
    // 2 KB per 100 ms: 20 KB/s against 5 frames x 5.2 KB per second.
    rig.link_bytes_per_step = 2_000;
    let mut out = Vec::new();
    while rig.clock.now() < 6_000 * MS {
        out.extend(rig.step(100 * MS));
    }
    rig.link_bytes_per_step = usize::MAX;
    ask(&mut rig, Request::StopStream, 2);
    for _ in 0..10 {
        out.extend(rig.step(MS));
    }
    let seqs: Vec<u32> = decode_all(&out)
        .into_iter()
        .filter_map(|(_, r)| match r {
            Response::Histogram(h) => {
                assert!(
                    h.counts == expected(h.sequence),
                    "frame {} is not measurement {}",
                    h.sequence,
                    h.sequence
                );
                Some(h.sequence)
            }
            _ => None,
        })
        .collect();
    let status = rig.firmware.status();
    assert!(status.frames_dropped > 0);
    assert!(seqs.windows(2).all(|w| w[1] > w[0]));
    assert_eq!(
        seqs.len() as u32 + status.frames_dropped,
        status.frames_produced
    );
}

#[test]
fn safety_rules_hold_through_the_byte_interface() {
    let mut rig = MockRig::new(None::<(SyntheticPeak, bool)>, None, 0);
    let p = PulseConfig {
        width_ns: 10,
        period_ns: 100_000,
        count: 10,
    };
    assert_eq!(
        ask(&mut rig, Request::SetPulse(p), 1),
        Response::Ack { of: 0x02 }
    );
    assert_eq!(
        ask(&mut rig, Request::Fire, 2),
        Response::Refused {
            of: 0x05,
            code: ErrorCode::NotArmed
        }
    );
    let too_fast = PulseConfig {
        width_ns: 10,
        period_ns: 1_000,
        count: 10,
    };
    assert_eq!(
        ask(&mut rig, Request::SetPulse(too_fast), 3),
        Response::Refused {
            of: 0x02,
            code: ErrorCode::RateTooHigh
        }
    );
    assert_eq!(ask(&mut rig, Request::Arm, 4), Response::Ack { of: 0x03 });
    assert_eq!(ask(&mut rig, Request::Fire, 5), Response::Ack { of: 0x05 });
    rig.step(250_000);
    rig.interlock.set_closed(false);
    rig.step(100_000);
    assert!(!rig.firmware.is_armed());
    // Pulses at 0, 100, 200, 300 us before the interlock opened at 350 us.
    assert_eq!(rig.pulser.pulses().len(), 4);
    assert_eq!(
        ask(
            &mut rig,
            Request::StartStream {
                spad_map: 1,
                rate_hz: 5
            },
            6
        ),
        Response::Refused {
            of: 0x07,
            code: ErrorCode::SensorAbsent
        }
    );
    // Line noise is refused, not obeyed.
    rig.write(&[0x55, 0x12, 0x00]);
    let replies = decode_all(&rig.step(0));
    assert_eq!(
        replies,
        vec![(
            0,
            Response::Refused {
                of: 0,
                code: ErrorCode::BadFrame
            }
        )]
    );
}

#[test]
fn a_second_start_reconfigures_a_stopped_sensor() {
    let mut rig = MockRig::new(Some((SyntheticPeak, true)), None, 0);
    assert_eq!(
        ask(
            &mut rig,
            Request::StartStream {
                spad_map: 1,
                rate_hz: 5
            },
            1
        ),
        Response::Ack { of: 0x07 }
    );
    for _ in 0..3_000 {
        rig.step(100_000);
    }
    assert_eq!(
        ask(
            &mut rig,
            Request::StartStream {
                spad_map: 6,
                rate_hz: 2
            },
            2
        ),
        Response::Ack { of: 0x07 }
    );
    let sensor = rig.sensor().unwrap().bus_mut();
    assert_eq!((sensor.config.period_ms, sensor.config.spad_map), (500, 6));
    assert!(sensor.is_measuring());
}

/// Ten minutes of simulated time at 5 Hz through the whole core (not the soak over a
/// pseudo-terminal at 30 frames per second, which is the host's): every one of the 3000
/// measurements arrives, in order, count for count, and nothing is dropped or overrun (the
/// 3000th starts 600 s after the start command and takes about 100 ms to read; the 3001st
/// would start at 600.2 s).
#[test]
fn ten_simulated_minutes_lose_nothing() {
    let mut rig = MockRig::new(Some((SyntheticPeak, true)), None, 0);
    ask(
        &mut rig,
        Request::StartStream {
            spad_map: 1,
            rate_hz: 5,
        },
        1,
    );
    let mut reader = FrameReader::<MAX_FRAME_LEN>::new();
    let mut next = 0u32;
    while rig.clock.now() < 600_150 * MS {
        for b in rig.step(MS) {
            if let Some(f) = reader.push(b) {
                if let (_, Response::Histogram(h)) = Response::decode(f.unwrap()).unwrap() {
                    assert_eq!(h.sequence, next);
                    assert!(h.counts == expected(next), "frame {next}");
                    next += 1;
                }
            }
        }
    }
    assert_eq!(next, 3_000);
    let status = rig.firmware.status();
    assert_eq!((status.frames_produced, status.frames_dropped), (3_000, 0));
    assert_eq!(rig.sensor().unwrap().bus_mut().measurements_overrun, 0);
}
