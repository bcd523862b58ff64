//! The ams TMF882x text stream end to end through the binary, over a real pseudo-terminal:
//! `tprf mock-rig --text` streams frames (with faults when told), `tprf capture --dialect
//! tmf882x-text` records them, and every frame kept is compared with what the rig sent,
//! rebuilt here from the rig's seed (`mock::tmf882x_text::TextRig`): a frame merged from two
//! sent frames, or one with a line of a neighbour, cannot equal any of them.
#![cfg(unix)]

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tprf::capture::{HistogramFrame, HistogramManifest, read_capture};
use tprf::mock::tmf882x_text::{DEFAULT_SENSOR, TextRig};

const SEED: u64 = 5;

/// A `tprf mock-rig --text` child and the terminal path it printed; killed when dropped.
struct Rig {
    child: Child,
    path: String,
}

impl Rig {
    fn start(extra: &[&str]) -> Rig {
        let seed = SEED.to_string();
        let mut child = Command::new(env!("CARGO_BIN_EXE_tprf"))
            .args(["mock-rig", "--text", "--seed", &seed])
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
        format!("ASRL{}::1000000::INSTR", self.path)
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn capture_command(rig: &Rig, frames: u32, timeout_s: &str, dir: &Path) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_tprf"));
    command
        .args(["capture", "--device", &rig.resource()])
        .args(["--dialect", "tmf882x-text", "--frames", &frames.to_string()])
        .args(["--frame-timeout-s", timeout_s, "-o"])
        .arg(dir);
    command
}

fn capture(rig: &Rig, frames: u32, dir: &Path) -> Output {
    capture_command(rig, frames, "20", dir)
        .output()
        .expect("run tprf capture")
}

/// The rig as the child runs it, rebuilt in this process from the same seed.
fn sent() -> TextRig {
    let sensor = tprf::sensor::load_sensor(DEFAULT_SENSOR).unwrap();
    TextRig::render(None, &sensor, SEED).unwrap()
}

/// The capture read back with every checksum verified.
fn read(dir: &Path) -> (HistogramManifest, Vec<HistogramFrame>) {
    let capture = read_capture(dir).unwrap_or_else(|e| panic!("{e}"));
    let manifest = capture
        .manifest
        .as_histogram()
        .expect("a histogram capture")
        .clone();
    let frames = capture.histogram().expect("histogram data").frames.clone();
    (manifest, frames)
}

/// Each frame's measurement number, after checking the frame is exactly the one the rig sent
/// under that number.
fn numbers_checked(rig: &TextRig, m: &HistogramManifest, frames: &[HistogramFrame]) -> Vec<u64> {
    assert_eq!(m.frames.len(), frames.len());
    m.frames
        .iter()
        .zip(frames)
        .map(|(record, frame)| {
            let n = record
                .chip
                .expect("the #Obj line's chip fields")
                .measurement_number;
            let sent = rig.frame(n);
            assert_eq!(frame.zones, sent.zones, "frame {n}'s zones");
            assert_eq!(
                frame.reference.as_deref(),
                Some(&sent.reference[..]),
                "frame {n}"
            );
            n
        })
        .collect()
}

fn text(output: &Output) -> String {
    format!(
        "status {:?}\nstdout {}\nstderr {}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

#[test]
fn capture_records_frames_from_the_mock_rig_over_a_pseudo_terminal() {
    let rig = Rig::start(&["--fps", "60"]);
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("rig");
    let out = capture(&rig, 8, &bundle);
    assert!(out.status.success(), "{}", text(&out));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.starts_with("captured 8 frames and 0 gaps"), "{said}");
    let (m, frames) = read(&bundle);
    assert!(m.complete);
    assert!(m.gaps.is_empty(), "{:?}", m.gaps);
    assert_eq!(
        numbers_checked(&sent(), &m, &frames),
        (1..=8).collect::<Vec<u64>>()
    );
    assert_eq!((m.zones, m.bins, m.reference), (9, 128, true));
    // Every byte the rig sent is kept, and each frame's own 31 lines beside it.
    let log = m.stream_log.as_ref().expect("a stream log");
    let stream = std::fs::read(bundle.join(&log.file)).unwrap();
    assert!(stream.len() as u64 >= log.bytes && log.bytes > 0);
    let first = std::fs::read_to_string(bundle.join(&m.frames[0].raw.clone().unwrap())).unwrap();
    assert_eq!(first.lines().count(), 31);
    assert!(stream.starts_with(first.as_bytes()));
    // The #Obj results go with each frame.
    assert_eq!(frames[0].on_chip.len(), 18);
    assert_eq!(frames[0].temperature_c, Some(25.0));
    // The live reader and `tprf import ams-text` of the kept stream write the same frames.
    let imported = dir.path().join("imported");
    let out = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .args(["import", "ams-text"])
        .arg(bundle.join(&log.file))
        .arg("-o")
        .arg(&imported)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    for f in &m.frames {
        for name in [f.csv.clone(), f.raw.clone().unwrap()] {
            let live = std::fs::read(bundle.join(&name)).unwrap();
            assert_eq!(live, std::fs::read(imported.join(&name)).unwrap(), "{name}");
        }
    }
}

#[test]
fn a_faulty_stream_gives_one_gap_per_damaged_frame_and_never_a_merged_frame() {
    // Frame by frame: 1 begins at line 12; 3 loses sub-packet 11; 4 has sub-packet 6 twice;
    // 5 has a byte of 256; noise between 6 and 7 (skipped); noise inside 7; 8 loses its #Obj
    // line; 9 has sub-packet 0 twice, whose first copy is cut off by the second (a frame start);
    // 10's #Obj line comes twice (the frame is whole; the copy alone is a gap).
    let faults = [
        "start:12",
        "drop:3:12",
        "repeat:4:7",
        "corrupt:5:2",
        "garbage:6:31",
        "garbage:7:10",
        "drop:8:31",
        "repeat:9:1",
        "repeat:10:31",
    ];
    let mut args = vec!["--fps", "60"];
    for f in &faults {
        args.extend(["--fault", f]);
    }
    let rig = Rig::start(&args);
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("faulty");
    let out = capture(&rig, 5, &bundle);
    assert!(out.status.success(), "{}", text(&out));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("(1 other lines skipped"), "{said}");
    let (m, frames) = read(&bundle);
    assert!(m.complete);
    assert_eq!(numbers_checked(&sent(), &m, &frames), vec![2, 6, 9, 10, 11]);
    let gaps: Vec<(u32, &str)> = m
        .gaps
        .iter()
        .map(|g| (g.after_frame, g.problem.as_str()))
        .collect();
    let expected: [(u32, &str); 8] = [
        (0, "the log starts mid-frame"),
        (1, "sub-packet 11 is missing"),
        (1, "sub-packet 6 repeated"),
        (1, "(d127) 256 is not a byte"),
        (2, "is neither #Raw nor #Obj"),
        (2, "no #Obj line closes the frame"),
        (2, "the frame ends before its sub-packets are complete"),
        (4, "an #Obj line without its #Raw lines"),
    ];
    assert_eq!(gaps.len(), expected.len(), "{gaps:#?}");
    for ((after, problem), (want_after, want)) in gaps.iter().zip(expected) {
        assert_eq!(*after, want_after, "{problem}");
        assert!(problem.contains(want), "{problem:?} should say {want:?}");
    }
    // Each gap keeps its lines: frame 1's last 20, the whole of 3 (30 lines), the lone copy
    // of frame 9's sub-packet 0.
    let lines = |i: usize| {
        std::fs::read_to_string(bundle.join(&m.gaps[i].raw))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!((lines(0), lines(1), lines(6), lines(7)), (20, 30, 1, 1));
}

#[test]
fn a_stalled_stream_ends_the_capture_after_the_frame_timeout() {
    // One frame every 10 s: the first comes at once, then nothing for longer than 1.5 s.
    let rig = Rig::start(&["--fps", "0.1"]);
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("stalled");
    let out = capture_command(&rig, 3, "1.5", &bundle).output().unwrap();
    assert_eq!(out.status.code(), Some(4), "{}", text(&out));
    let (m, frames) = read(&bundle);
    assert!(!m.complete);
    let why = m.interruption.clone().unwrap_or_default();
    assert!(
        why.contains("silent for 1.5 s") && why.contains("1 of 3 frames"),
        "{why}"
    );
    assert_eq!(numbers_checked(&sent(), &m, &frames), vec![1]);
}

#[test]
fn ctrl_c_ends_the_capture_keeping_every_frame_taken() {
    let rig = Rig::start(&["--fps", "10"]);
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("interrupted");
    let child = capture_command(&rig, 1000, "20", &bundle)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for a few frames on disk, then SIGINT this child (by its id).
    let manifest = bundle.join("capture.json");
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline
        && !std::fs::read_to_string(&manifest).is_ok_and(|t| t.contains("histogram-0003.csv"))
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    let sent_signal = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent_signal.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", text(&out));
    let (m, frames) = read(&bundle);
    assert!(!m.complete);
    let why = m.interruption.clone().unwrap_or_default();
    assert!(why.starts_with("interrupted (Ctrl-C)"), "{why}");
    let numbers = numbers_checked(&sent(), &m, &frames);
    assert!(numbers.len() >= 3, "{numbers:?}");
    assert_eq!(numbers, (1..=numbers.len() as u64).collect::<Vec<_>>());
}

#[test]
fn a_rig_that_hangs_up_mid_frame_leaves_the_frames_taken_and_a_gap() {
    let rig = Rig::start(&["--fps", "60", "--fault", "hang-up:4:15"]);
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("hung-up");
    let out = capture(&rig, 10, &bundle);
    assert_eq!(out.status.code(), Some(4), "a device fault: {}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("kept 3 frames and 1 gaps"), "{err}");
    let (m, frames) = read(&bundle);
    assert!(!m.complete);
    let why = m.interruption.clone().unwrap_or_default();
    assert!(why.contains("3 of 10 frames taken"), "{why}");
    assert_eq!(numbers_checked(&sent(), &m, &frames), vec![1, 2, 3]);
    assert_eq!(m.gaps.len(), 1);
    assert!(
        m.gaps[0]
            .problem
            .starts_with("the stream stopped mid-frame"),
        "{}",
        m.gaps[0].problem
    );
}

#[test]
fn a_second_host_picks_up_where_the_stream_is() {
    let rig = Rig::start(&["--fps", "60"]);
    let dir = tempfile::tempdir().unwrap();
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    let first = capture(&rig, 3, &one);
    assert!(first.status.success(), "{}", text(&first));
    let second = capture(&rig, 3, &two);
    assert!(second.status.success(), "{}", text(&second));
    let rig_frames = sent();
    let (m1, f1) = read(&one);
    assert_eq!(numbers_checked(&rig_frames, &m1, &f1), vec![1, 2, 3]);
    let (m2, f2) = read(&two);
    let later = numbers_checked(&rig_frames, &m2, &f2);
    assert!(
        later[0] > 3 && later.windows(2).all(|w| w[1] > w[0]),
        "{later:?}"
    );
}

/// Stream `seconds` at 30 frames per second and check that every frame arrives, in order,
/// with the capture's resident memory sampled as it runs.
fn soak(seconds: u32) {
    let frames = seconds * 30;
    let frames_text = frames.to_string();
    let rig = Rig::start(&["--fps", "30", "--frames", &frames_text]);
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("soak");
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_tprf"))
        .args(["capture", "--device", &rig.resource()])
        .args(["--dialect", "tmf882x-text", "--frames", &frames_text, "-o"])
        .arg(&bundle)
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
    let numbers: Vec<u64> = m
        .frames
        .iter()
        .map(|r| r.chip.unwrap().measurement_number)
        .collect();
    assert_eq!(
        numbers,
        (1..=u64::from(frames)).collect::<Vec<_>>(),
        "no frame lost"
    );
    // Spot-check the data of the first, a middle and the last frame.
    let rig_frames = sent();
    for i in [0, records.len() / 2, records.len() - 1] {
        assert_eq!(records[i].zones, rig_frames.frame(numbers[i]).zones);
    }
    // Memory: flat from a quarter of the way in to the end, 4 MB allowed whatever the length:
    // the manifest's entries are spooled to disk (about 1.1 kB a frame when they were held,
    // 20 MB over the 10-minute run), and a frame's counts or lines are over 20 kB.
    let quarter = rss_kib
        .iter()
        .find(|(t, _)| *t >= wall / 4.0)
        .map(|s| s.1)
        .expect("samples of the capture's memory");
    let peak = rss_kib.iter().map(|s| s.1).max().unwrap();
    let growth_kib = peak.saturating_sub(quarter);
    let allowed_kib = 4 * 1024;
    eprintln!(
        "soak: {frames} frames in {wall:.1} s ({:.1} frames/s), resident {quarter} kB at a quarter, \
         peak {peak} kB (growth {growth_kib} kB, bound {allowed_kib} kB)",
        f64::from(frames) / wall
    );
    assert!(
        growth_kib <= allowed_kib,
        "resident memory grew {growth_kib} kB"
    );
    // It kept pace: the rig's 30 frames/s, not slower (plus the rig's settle and start-up).
    assert!(
        wall < f64::from(seconds) * 1.1 + 5.0,
        "{wall} s for {frames} frames"
    );
}

#[test]
fn soak_30_seconds_at_30_frames_per_second() {
    soak(30);
}

#[test]
#[ignore = "10 minutes: cargo test --release --test tmf882x_text -- --ignored soak_10 --nocapture"]
fn soak_10_minutes_at_30_frames_per_second() {
    soak(600);
}
