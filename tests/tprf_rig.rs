//! tprf's own rig end to end: the host driver (`device::rig`, `stream::tprf_rig`) against the
//! firmware core of `firmware/` running on the simulated board (`mock::rig`), its TMF882x's
//! histograms rendered from the built-in scene through the `tmf8820` preset.
//!
//! Over a real pseudo-terminal (`tprf mock-rig --binary` and `tprf capture --dialect tprf-rig`,
//! two processes): a dropped frame, a corrupted frame and a port that goes away mid-stream
//! become gaps and an incomplete capture with every frame already written intact, each kept
//! frame equal, count for count, to a measurement the simulated sensor made (rebuilt here from
//! the rig's seed); a host killed mid-stream leaves a bundle whose every listed frame verifies,
//! and the rig serves the next host. In process (`mock::tprf-rig`): the pulser's requests and
//! the firmware's refusal codes through the driver.
#![cfg(unix)]

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};
use tprf::capture::{HistogramFrame, HistogramManifest, read_capture};
use tprf::device::rig::{ErrorCode, PulseConfig, RigLink, TriggerConfig, TriggerMode};
use tprf::device::transport::memory::MemoryTransport;
use tprf::mock::rig::{InProcessRig, measurement_counts};
use tprf::mock::rig_faults::RigFaults;
use tprf::mock::tmf882x_text::{DEFAULT_SENSOR, TextRig};

const SEED: u64 = 3;

/// A `tprf mock-rig --binary` child and the terminal path it printed; killed when dropped.
struct Rig {
    child: Child,
    path: String,
}

impl Rig {
    fn start(extra: &[&str]) -> Rig {
        let mut child = Command::new(env!("CARGO_BIN_EXE_tprf"))
            .args(["mock-rig", "--binary", "--seed", &SEED.to_string()])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start tprf mock-rig");
        let stdout = child.stdout.take().expect("the rig's stdout");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = BufReader::new(stdout).read_line(&mut line);
            let _ = tx.send(line);
        });
        let path = match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(line) if line.starts_with("/dev/") => line.trim().to_string(),
            other => {
                let _ = child.kill();
                panic!("tprf mock-rig printed no terminal path: {other:?}");
            }
        };
        Rig { child, path }
    }

    fn resource(&self) -> String {
        format!("ASRL{}::INSTR", self.path)
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn capture_command(rig: &Rig, frames: u32, dir: &Path) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_tprf"));
    command
        .args(["capture", "--device", &rig.resource()])
        .args(["--dialect", "tprf-rig", "--frames", &frames.to_string()])
        .args(["--frame-timeout-s", "20", "-o"])
        .arg(dir);
    command
}

fn text(out: &Output) -> String {
    format!(
        "status {:?}\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// The simulated sensor's histograms as the child renders them, rebuilt from the same seed.
fn scene() -> TextRig {
    let sensor = tprf::sensor::load_sensor(DEFAULT_SENSOR).unwrap();
    TextRig::render(None, &sensor, SEED).unwrap()
}

/// The capture read back with every checksum verified.
fn read(dir: &Path) -> (HistogramManifest, Vec<HistogramFrame>) {
    let capture = read_capture(dir).unwrap_or_else(|e| panic!("{e}"));
    let manifest = capture.manifest.as_histogram().unwrap().clone();
    let frames = capture.histogram().unwrap().frames.clone();
    (manifest, frames)
}

/// The firmware's sequence number of each frame, from its record's `source_position`.
fn sequences(m: &HistogramManifest) -> Vec<u32> {
    m.frames
        .iter()
        .map(|f| {
            let position = f.source_position.as_deref().unwrap();
            let number = position
                .strip_prefix("sequence ")
                .and_then(|p| p.split(',').next())
                .unwrap_or_else(|| panic!("{position}"));
            number.parse().unwrap()
        })
        .collect()
}

/// Each frame is a measurement the simulated sensor made, count for count, later ones later:
/// the measurement numbers found (a frame mixed from two measurements equals none).
fn measurements(rig: &TextRig, frames: &[HistogramFrame], seqs: &[u32]) -> Vec<u32> {
    let mut next = 0u32;
    frames
        .iter()
        .zip(seqs)
        .map(|(f, &seq)| {
            // A measurement the firmware never saw (replaced unread) takes no sequence
            // number, so measurement k >= sequence s.
            let k = (next.max(seq)..next.max(seq) + 40)
                .find(|&k| {
                    let counts = measurement_counts(rig, k);
                    let as_f64 =
                        |row: &[u32]| row.iter().map(|&c| f64::from(c)).collect::<Vec<_>>();
                    f.reference.as_deref() == Some(&as_f64(&counts[0])[..])
                        && f.zones
                            .iter()
                            .zip(&counts[1..])
                            .all(|(z, c)| z[..] == as_f64(c)[..])
                })
                .unwrap_or_else(|| {
                    panic!("frame of sequence {seq} is no measurement the sensor made")
                });
            next = k + 1;
            k
        })
        .collect()
}

#[test]
fn a_dropped_frame_a_corrupted_frame_and_a_hang_up_become_gaps_and_every_frame_is_kept() {
    let rig = Rig::start(&[
        "--fault",
        "drop:3",
        "--fault",
        "corrupt:6",
        "--fault",
        "hang-up:9",
    ]);
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("faults");
    let out = capture_command(&rig, 30, &bundle).output().unwrap();
    // The port went away mid-stream: a device fault, the capture closed incomplete.
    assert_eq!(out.status.code(), Some(4), "{}", text(&out));
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("8 frames and 3 gaps"), "{said}");
    let (m, frames) = read(&bundle);
    assert!(!m.complete);
    let why = m.interruption.as_deref().unwrap();
    assert!(why.contains("8 of 30 frames taken"), "{why}");
    let seqs = sequences(&m);
    assert_eq!(
        seqs,
        [0, 1, 2, 4, 5, 7, 8, 9][..],
        "the frames up to the hang-up, none merged"
    );
    let ks = measurements(&scene(), &frames, &seqs);
    assert!(ks.windows(2).all(|w| w[0] < w[1]), "{ks:?}");
    // The gaps, in order: the dropped number, the refused frame, the number it carried.
    let gaps: Vec<(&str, &str, u32)> = m
        .gaps
        .iter()
        .map(|g| {
            (
                g.source_position.as_str(),
                g.problem.as_str(),
                g.after_frame,
            )
        })
        .collect();
    assert_eq!(gaps.len(), 3, "{gaps:?}");
    assert_eq!(gaps[0].0, "sequence 3-3");
    assert!(gaps[0].1.contains("sequence number 3 missing"), "{gaps:?}");
    assert_eq!(gaps[0].2, 3);
    assert!(gaps[1].1.starts_with("refused: CRC mismatch"), "{gaps:?}");
    assert_eq!(gaps[1].2, 5);
    assert_eq!(gaps[2].0, "sequence 6-6");
    assert!(
        gaps[2].1.contains("a frame refused by its checks"),
        "{gaps:?}"
    );
    // The refused frame's bytes are kept, as hex, and are one whole frame of the protocol.
    let refused = std::fs::read_to_string(bundle.join(&m.gaps[1].raw)).unwrap();
    let bytes: Vec<u8> = refused
        .lines()
        .flat_map(|l| {
            (0..l.len())
                .step_by(2)
                .map(|i| u8::from_str_radix(&l[i..i + 2], 16).unwrap())
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(bytes.last(), Some(&0));
    let mut copy = bytes.clone();
    assert!(matches!(
        tprf_protocol::Response::decode(&mut copy),
        Err(tprf_protocol::DecodeError::Crc { .. })
    ));
    // The stream log holds what came, and capture.json vouches for it (read_capture checked),
    // so it is not reported as an unlisted file.
    let capture = read_capture(&bundle).unwrap();
    assert!(
        capture.unlisted_files.is_empty(),
        "{:?}",
        capture.unlisted_files
    );
    let log = m.stream_log.as_ref().unwrap();
    assert_eq!(log.file, "stream.raw.bin");
    assert!(log.bytes > 7 * 5000, "{log:?}");
}

#[test]
fn a_host_killed_mid_stream_keeps_its_frames_and_the_rig_serves_the_next_host() {
    let rig = Rig::start(&[]);
    let dir = tempfile::tempdir().unwrap();
    let first = dir.path().join("first");
    let mut child = capture_command(&rig, 1000, &first)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until capture.json lists a few frames, then kill the host outright.
    let started = Instant::now();
    loop {
        let listed = std::fs::read(first.join("capture.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .and_then(|v| v["frames"].as_array().map(|a| a.len()))
            .unwrap_or(0);
        if listed >= 4 {
            break;
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no frames came"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    // Every frame capture.json lists is on disk and verifies; any written after its last
    // rewrite is an unlisted file, not a damaged one.
    let capture = read_capture(&first).unwrap_or_else(|e| panic!("{e}"));
    let m = capture.manifest.as_histogram().unwrap().clone();
    let frames = capture.histogram().unwrap().frames.clone();
    assert!(!m.complete);
    assert!(frames.len() >= 4);
    let seqs = sequences(&m);
    assert_eq!(
        seqs,
        (seqs[0]..seqs[0] + seqs.len() as u32).collect::<Vec<_>>()
    );
    measurements(&scene(), &frames, &seqs);
    for name in &capture.unlisted_files {
        assert!(
            name.starts_with("histogram-") || name == "stream.raw.bin",
            "{name}"
        );
    }
    // The rig runs on: the next host gets a whole capture, its numbers after the first's.
    let second = dir.path().join("second");
    let out = capture_command(&rig, 3, &second).output().unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let (m2, frames2) = read(&second);
    assert!(m2.complete && m2.gaps.is_empty(), "{:?}", m2.gaps);
    let seqs2 = sequences(&m2);
    assert!(seqs2[0] > *seqs.last().unwrap(), "{seqs2:?} after {seqs:?}");
    assert_eq!(seqs2, (seqs2[0]..seqs2[0] + 3).collect::<Vec<_>>());
    measurements(&scene(), &frames2, &seqs2);
}

#[test]
fn the_pulser_answers_through_the_driver_and_refuses_by_code() {
    let rig = InProcessRig::start(Arc::new(scene()), RigFaults::default());
    let mut link = RigLink::new(MemoryTransport::new(rig, "mock::tprf-rig"));
    let id = link.identify().unwrap();
    assert!(id.capabilities.pulser() && id.capabilities.sensor());
    let limits = id.limits;
    // Fire while disarmed, and armed with no pulse configured: refused, by code.
    assert_eq!(link.fire().unwrap_err().code(), Some(ErrorCode::NotArmed));
    link.arm().unwrap();
    assert_eq!(
        link.fire().unwrap_err().code(),
        Some(ErrorCode::NoPulseConfigured)
    );
    link.disarm().unwrap();
    // A duty cycle over the firmware's limit, whatever the host asks.
    let too_wide = PulseConfig {
        width_ns: 1000,
        period_ns: 10_000,
        count: 10,
    };
    let err = link.set_pulse(too_wide).unwrap_err();
    assert_eq!(err.code(), Some(ErrorCode::DutyCycleTooHigh), "{err}");
    assert!(err.to_string().contains("duty cycle"), "{err}");
    let pulse = PulseConfig {
        width_ns: 10,
        period_ns: 1_000_000,
        count: 5,
    };
    assert!(
        u64::from(pulse.width_ns) * 1_000_000 / u64::from(pulse.period_ns)
            <= u64::from(limits.max_duty_ppm)
    );
    link.set_pulse(pulse).unwrap();
    link.set_trigger(TriggerConfig {
        mode: TriggerMode::FirstPulse,
        lead_ns: 100,
        width_ns: 50,
        active_high: true,
    })
    .unwrap();
    assert_eq!(link.fire().unwrap_err().code(), Some(ErrorCode::NotArmed));
    link.arm().unwrap();
    assert!(link.status().unwrap().armed);
    link.fire().unwrap();
    // The burst of 5 pulses at 1 kHz is over within 5 ms of simulated (= wall) time.
    let deadline = Instant::now() + Duration::from_secs(5);
    let fired = loop {
        let s = link.status().unwrap();
        if s.pulses_fired >= 5 || Instant::now() > deadline {
            break s.pulses_fired;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!(fired, 5);
    link.disarm().unwrap();
    let s = link.status().unwrap();
    assert!(!s.armed && s.interlock_closed);
    assert_eq!(link.fire().unwrap_err().code(), Some(ErrorCode::NotArmed));
}

/// Stream `seconds` of histograms at 5 frames per second from `tprf mock-rig --binary` into
/// `tprf capture --dialect tprf-rig`, sampling the capture's resident memory: every frame in
/// order, none missing, memory flat.
fn soak(seconds: u32) {
    let frames = seconds * 5;
    let rig = Rig::start(&[]);
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("soak");
    let started = Instant::now();
    let mut child = capture_command(&rig, frames, &bundle)
        .args(["--rate-hz", "5"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status_file = format!("/proc/{}/status", child.id());
    let mut rss_kib: Vec<(f64, u64)> = Vec::new();
    while child.try_wait().unwrap().is_none() {
        if let Some(kib) = std::fs::read_to_string(&status_file).ok().and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        }) {
            rss_kib.push((started.elapsed().as_secs_f64(), kib));
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    let out = child.wait_with_output().unwrap();
    let wall = started.elapsed().as_secs_f64();
    assert!(out.status.success(), "{}", text(&out));
    let (m, records) = read(&bundle);
    assert!(m.complete && m.gaps.is_empty(), "{:?}", m.gaps);
    let seqs = sequences(&m);
    assert_eq!(seqs, (0..frames).collect::<Vec<_>>(), "no frame lost");
    let rig_scene = scene();
    for i in [0, records.len() / 2, records.len() - 1] {
        measurements(&rig_scene, &records[i..=i], &seqs[i..=i]);
    }
    let quarter = rss_kib
        .iter()
        .find(|(t, _)| *t >= wall / 4.0)
        .map(|s| s.1)
        .expect("samples of the capture's memory");
    let peak = rss_kib.iter().map(|s| s.1).max().unwrap();
    let growth_kib = peak.saturating_sub(quarter);
    // Flat: nothing held per frame (a frame's counts are 5 kB; its manifest entry is spooled
    // to disk), so the bound does not grow with the frames.
    let allowed_kib = 4 * 1024;
    eprintln!(
        "soak (binary): {frames} frames in {wall:.1} s ({:.2} frames/s), resident {quarter} kB at \
         a quarter, peak {peak} kB (growth {growth_kib} kB, bound {allowed_kib} kB)",
        f64::from(frames) / wall
    );
    assert!(
        growth_kib <= allowed_kib,
        "resident memory grew {growth_kib} kB"
    );
    assert!(
        wall < f64::from(seconds) * 1.1 + 5.0,
        "{wall} s for {frames} frames"
    );
}

#[test]
#[ignore = "10 minutes: cargo test --release --test tprf_rig -- --ignored soak_10 --nocapture"]
fn soak_10_minutes_at_5_frames_per_second() {
    soak(600);
}

#[test]
fn soak_30_seconds_at_5_frames_per_second() {
    soak(30);
}
