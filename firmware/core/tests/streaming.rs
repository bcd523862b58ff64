//! Histogram streaming through the command handler: frames from a simulated sensor go out as
//! protocol frames with consecutive sequence numbers while the link keeps up; when it does not,
//! the queue fills, new frames are dropped and counted, and the host sees each drop as a gap in
//! the sequence (never a reordered or duplicated frame). Stream requests outside what the
//! firmware supports are refused by code.

mod common;

use common::{INFO, SimInterlock, SimPulser};
use tprf_firmware_core::outbox::Reply;
use tprf_firmware_core::{Firmware, Sensor, SensorFault};
use tprf_protocol::{BINS, CHANNELS, ErrorCode, FrameReader, MAX_FRAME_LEN, Request, Response};

/// A sensor that completes a frame at every poll while started; frame k has every count = k.
struct EverPoll {
    started: bool,
    frames: u32,
    counts: [[u32; BINS]; CHANNELS],
    fail_next: bool,
}

impl Sensor for EverPoll {
    fn present(&self) -> bool {
        true
    }
    fn start(&mut self, _: u8, _: u16) -> Result<(), SensorFault> {
        self.started = true;
        Ok(())
    }
    fn stop(&mut self) {
        self.started = false;
    }
    fn poll(&mut self) -> Result<Option<&[[u32; BINS]; CHANNELS]>, SensorFault> {
        if !self.started {
            return Ok(None);
        }
        if std::mem::take(&mut self.fail_next) {
            self.frames += 1;
            return Err(SensorFault::FrameLost);
        }
        self.counts = [[self.frames; BINS]; CHANNELS];
        self.frames += 1;
        Ok(Some(&self.counts))
    }
}

fn firmware() -> Firmware<SimPulser, SimInterlock, EverPoll, 3> {
    let interlock = common::rig().interlock;
    let sensor = EverPoll {
        started: false,
        frames: 0,
        counts: [[0; BINS]; CHANNELS],
        fail_next: false,
    };
    Firmware::new(INFO, SimPulser::default(), interlock, sensor)
}

/// Decodes every frame in `bytes`: histogram sequence numbers (checking each frame's counts
/// against its sequence) and other responses.
fn decode(bytes: &[u8]) -> (Vec<u32>, Vec<Response>) {
    let mut reader = FrameReader::<MAX_FRAME_LEN>::new();
    let (mut seqs, mut others) = (Vec::new(), Vec::new());
    for &b in bytes {
        if let Some(frame) = reader.push(b) {
            let (_, r) = Response::decode(frame.expect("fits")).expect("valid frame");
            match r {
                Response::Histogram(h) => {
                    assert!(
                        h.counts.iter().flatten().all(|&c| c == h.sequence),
                        "frame {} carries another frame's counts",
                        h.sequence
                    );
                    seqs.push(h.sequence);
                }
                other => others.push(other),
            }
        }
    }
    (seqs, others)
}

fn drain(
    fw: &mut Firmware<SimPulser, SimInterlock, EverPoll, 3>,
    budget: usize,
    out: &mut Vec<u8>,
) {
    let mut left = budget;
    fw.transmit(&mut |b: &[u8]| {
        let n = b.len().min(left);
        out.extend_from_slice(&b[..n]);
        left -= n;
        n
    });
}

#[test]
fn a_fast_link_gets_every_frame_in_order() {
    let mut fw = firmware();
    assert!(matches!(
        fw.handle(
            Request::StartStream {
                spad_map: 1,
                rate_hz: 30
            },
            0
        ),
        Reply::Ack { .. }
    ));
    let mut out = Vec::new();
    for t in 1..=20u64 {
        fw.poll(t * 33_000_000);
        drain(&mut fw, usize::MAX, &mut out);
    }
    let (seqs, _) = decode(&out);
    assert_eq!(seqs, (0..20).collect::<Vec<_>>());
    assert_eq!(fw.status().frames_dropped, 0);
}

#[test]
fn a_slow_link_sees_drops_as_sequence_gaps() {
    let mut fw = firmware();
    fw.handle(
        Request::StartStream {
            spad_map: 1,
            rate_hz: 30,
        },
        0,
    );
    let mut out = Vec::new();
    // 3 frames per poll round but only about one frame's bytes of link per round.
    for t in 1..=60u64 {
        for k in 0..3 {
            fw.poll(t * 100_000_000 + k);
        }
        drain(&mut fw, 5_300, &mut out);
    }
    // Then the link catches up.
    fw.handle(Request::StopStream, 7_000_000_000);
    for _ in 0..10 {
        drain(&mut fw, usize::MAX, &mut out);
    }
    let (seqs, _) = decode(&out);
    let status = fw.status();
    // 180 polls while streaming, and the one StopStream runs before it stops.
    assert_eq!(status.frames_produced, 181);
    assert!(
        status.frames_dropped > 0,
        "the link was too slow: some frames must drop"
    );
    assert!(
        seqs.windows(2).all(|w| w[0] < w[1]),
        "sequence strictly increasing"
    );
    assert_eq!(
        seqs.len() as u32 + status.frames_dropped,
        status.frames_produced,
        "every frame sent or counted dropped"
    );
    let gaps: u32 = seqs.windows(2).map(|w| w[1] - w[0] - 1).sum::<u32>()
        + seqs[0]
        + (status.frames_produced - 1 - seqs.last().unwrap());
    assert_eq!(
        gaps, status.frames_dropped,
        "the host can count every drop from the gaps"
    );
}

#[test]
fn a_frame_lost_in_the_sensor_takes_a_sequence_number() {
    let mut fw = firmware();
    fw.handle(
        Request::StartStream {
            spad_map: 1,
            rate_hz: 10,
        },
        0,
    );
    let mut out = Vec::new();
    fw.poll(1);
    drain(&mut fw, usize::MAX, &mut out);
    fw.sensor_mut().fail_next = true;
    fw.poll(2);
    fw.poll(3);
    drain(&mut fw, usize::MAX, &mut out);
    assert_eq!(decode(&out).0, vec![0, 2]);
    assert_eq!(fw.status().frames_dropped, 1);
}

#[test]
fn stream_requests_outside_the_supported_set_are_refused() {
    let mut fw = firmware();
    let refused = |r: Reply| match r {
        Reply::Refused { code, .. } => code,
        other => panic!("expected a refusal, got {other:?}"),
    };
    assert_eq!(
        refused(fw.handle(
            Request::StartStream {
                spad_map: 1,
                rate_hz: 0
            },
            0
        )),
        ErrorCode::StreamRateOutOfRange
    );
    assert_eq!(
        refused(fw.handle(
            Request::StartStream {
                spad_map: 1,
                rate_hz: 31
            },
            0
        )),
        ErrorCode::StreamRateOutOfRange
    );
    // 7 is a 4x4 map (time-multiplexed), not one 3x3 measurement per frame.
    assert_eq!(
        refused(fw.handle(
            Request::StartStream {
                spad_map: 7,
                rate_hz: 10
            },
            0
        )),
        ErrorCode::UnsupportedSpadMap
    );
    let mut pulser_only: Firmware<SimPulser, SimInterlock, tprf_firmware_core::NoSensor, 2> =
        Firmware::new(
            INFO,
            SimPulser::default(),
            common::rig().interlock,
            tprf_firmware_core::NoSensor,
        );
    assert_eq!(
        refused(pulser_only.handle(
            Request::StartStream {
                spad_map: 1,
                rate_hz: 10
            },
            0
        )),
        ErrorCode::SensorAbsent
    );
    let none: Option<EverPoll> = None;
    assert!(!none.present());
}
