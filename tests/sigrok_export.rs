//! `tprf export CAPTURE -o FILE.sr`: a capture from the mock, exported, read back by tprf's own
//! sigrok importer with every sample equal, and (ignored unless asked for, as it needs Debian's
//! sigrok-cli, which `.ci/run` installs) read by `sigrok-cli -i` with the same rate, channels,
//! sample count and, through its float WAV output, the same float32 samples; and a session
//! sigrok-cli itself wrote (its demo device) imported with the samples sigrok-cli reads.

use std::path::Path;
use std::process::Command;
use tprf::capture::read_capture;

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

fn run_ok(command: &mut Command) -> String {
    let out = command.output().unwrap();
    assert!(
        out.status.success(),
        "{command:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A two-shot capture from the Rigol mock at 1 us/div (250 MSa/s, 3 000 points), exported.
fn exported(dir: &Path) -> (tprf::capture::Capture, std::path::PathBuf) {
    let bundle = dir.join("capture");
    run_ok(
        tprf()
            .args([
                "capture",
                "--device",
                "mock::rigol",
                "--shots",
                "2",
                "--points",
                "3000",
            ])
            .args(["--seconds-per-div", "1e-6", "-o"])
            .arg(&bundle),
    );
    let session = dir.join("capture.sr");
    let said = run_ok(tprf().arg("export").arg(&bundle).arg("-o").arg(&session));
    assert!(said.contains("2 shots of 3000 points at 250 MHz"), "{said}");
    (read_capture(&bundle).unwrap(), session)
}

#[test]
fn an_exported_session_reads_back_with_every_sample() {
    let dir = tempfile::tempdir().unwrap();
    let (capture, session) = exported(dir.path());
    let bytes = std::fs::read(&session).unwrap();
    let back = tprf::import::sigrok_sr::parse(&bytes, &session, "V").unwrap();
    assert_eq!(back.channels.len(), 2);
    for (shot, channel) in capture.shots().iter().zip(&back.channels) {
        assert_eq!(channel.values, shot.waveform.volts);
        assert!((channel.dt_s - shot.waveform.dt_s).abs() < 1e-18);
    }
    assert_eq!(back.channels[1].name, "CH1 shot 2");
    // Through the importer's command too: a capture with the same samples.
    let again = dir.path().join("again");
    run_ok(
        tprf()
            .args(["import", "sigrok-sr"])
            .arg(&session)
            .arg("-o")
            .arg(&again),
    );
    let imported = read_capture(&again).unwrap();
    for (a, b) in capture.shots().iter().zip(imported.shots()) {
        assert_eq!(a.waveform.volts, b.waveform.volts);
    }
}

#[test]
fn a_capture_without_scope_shots_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = tprf()
        .arg("export")
        .arg(dir.path().join("absent"))
        .arg("-o")
        .arg(dir.path().join("x.sr"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("absent"), "{stderr}");
    assert!(!dir.path().join("x.sr").exists());
}

#[test]
#[ignore = "needs Debian's sigrok-cli (apt-get install sigrok-cli); run with --ignored"]
fn sigrok_cli_reads_the_exported_session_with_the_same_samples() {
    let dir = tempfile::tempdir().unwrap();
    let (capture, session) = exported(dir.path());
    let show = Command::new("sigrok-cli")
        .arg("-i")
        .arg(&session)
        .arg("--show")
        .output()
        .unwrap_or_else(|e| panic!("cannot run sigrok-cli ({e}): this test needs it"));
    let text = String::from_utf8_lossy(&show.stdout);
    assert!(show.status.success(), "{text}");
    for expected in [
        "Samplerate: 250000000",
        "Channels: 2",
        "- CH1 shot 1: analog",
        "- CH1 shot 2: analog",
        "Analog sample count: 3000",
    ] {
        assert!(text.contains(expected), "{expected:?} not in {text}");
    }
    // sigrok-cli's WAV output writes the analog samples as IEEE float32, interleaved.
    let samples = sigrok_wav_samples(&session, &dir.path().join("capture.wav"));
    let shots = capture.shots();
    assert_eq!(samples.len(), 2 * 3000);
    for (i, pair) in samples.chunks_exact(2).enumerate() {
        assert_eq!(pair[0], shots[0].waveform.volts[i], "shot 1 sample {i}");
        assert_eq!(pair[1], shots[1].waveform.volts[i], "shot 2 sample {i}");
    }
}

/// sigrok-cli's float WAV output of a session: the interleaved float32 samples.
fn sigrok_wav_samples(session: &Path, wav: &Path) -> Vec<f32> {
    let out = Command::new("sigrok-cli")
        .arg("-i")
        .arg(session)
        .args(["-O", "wav", "-o"])
        .arg(wav)
        .output()
        .unwrap_or_else(|e| panic!("cannot run sigrok-cli ({e}): this test needs it"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(wav).unwrap();
    let data = bytes
        .windows(4)
        .position(|w| w == b"data")
        .expect("a data chunk")
        + 8;
    bytes[data..]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

#[test]
#[ignore = "needs Debian's sigrok-cli (apt-get install sigrok-cli); run with --ignored"]
fn sigrok_cli_s_own_session_imports_with_its_samples() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("demo.sr");
    let out = Command::new("sigrok-cli")
        .args([
            "-d",
            "demo",
            "--channels",
            "A0,A1",
            "--samples",
            "500",
            "-o",
        ])
        .arg(&session)
        .output()
        .unwrap_or_else(|e| panic!("cannot run sigrok-cli ({e}): this test needs it"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let imported =
        tprf::import::sigrok_sr::parse(&std::fs::read(&session).unwrap(), &session, "V").unwrap();
    assert_eq!(imported.channels.len(), 2);
    assert_eq!(imported.channels[0].name, "A0");
    // The demo device's default rate.
    assert!((imported.channels[0].dt_s - 5e-6).abs() < 1e-15);
    let samples = sigrok_wav_samples(&session, &dir.path().join("demo.wav"));
    assert_eq!(samples.len(), 2 * 500);
    for (i, pair) in samples.chunks_exact(2).enumerate() {
        assert_eq!(pair[0], imported.channels[0].values[i], "A0 sample {i}");
        assert_eq!(pair[1], imported.channels[1].values[i], "A1 sample {i}");
    }
}

/// The columns of sigrok-cli CSV text (the rows after its label line), per channel: read here
/// by splitting lines, independently of the importer.
fn csv_columns(text: &str) -> Vec<Vec<f64>> {
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with(';') && !l.contains(':') && !l.trim().is_empty())
        .skip(1)
        .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
        .collect();
    (0..rows[0].len())
        .map(|c| rows.iter().map(|r| r[c]).collect())
        .collect()
}

/// `tprf import sigrok-csv` of `csv`: each shot's volts, in channel order, and its sample
/// interval.
fn imported_csv(dir: &Path, csv: &Path) -> Vec<(Vec<f64>, f64)> {
    let bundle = dir.join("imported");
    run_ok(
        tprf()
            .args(["import", "sigrok-csv"])
            .arg(csv)
            .arg("-o")
            .arg(&bundle),
    );
    let capture = read_capture(&bundle).unwrap();
    let tprf::capture::CaptureData::Scope(shots) = capture.data else {
        panic!("a sigrok CSV imports as scope shots")
    };
    shots
        .iter()
        .map(|s| {
            (
                s.waveform.volts.iter().map(|&v| f64::from(v)).collect(),
                s.waveform.dt_s,
            )
        })
        .collect()
}

#[test]
fn the_csv_debian_s_sigrok_cli_writes_imports_with_its_columns() {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/sigrok/demo-sigrok-cli-0.5.2.csv");
    let text = std::fs::read_to_string(&fixture).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let shots = imported_csv(dir.path(), &fixture);
    let columns = csv_columns(&text);
    assert_eq!(shots.len(), columns.len());
    for ((volts, dt), column) in shots.iter().zip(&columns) {
        assert_eq!(volts.len(), 6);
        for (v, c) in volts.iter().zip(column) {
            // Stored as float32.
            assert!((v - c).abs() <= 1e-6 * c.abs().max(1.0), "{v} against {c}");
        }
        assert!((dt - 1.0 / 200e3).abs() < 1e-15, "dt {dt}");
    }
}

#[test]
#[ignore = "needs Debian's sigrok-cli (apt-get install sigrok-cli); run with --ignored"]
fn sigrok_cli_csv_of_its_demo_device_imports_with_its_columns() {
    let out = Command::new("sigrok-cli")
        .args(["-d", "demo", "--samples", "50", "-C", "A1,A2", "-O", "csv"])
        .output()
        .unwrap_or_else(|e| panic!("cannot run sigrok-cli ({e}): this test needs it"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("demo.csv");
    std::fs::write(&csv, &out.stdout).unwrap();
    let columns = csv_columns(&String::from_utf8_lossy(&out.stdout));
    let shots = imported_csv(dir.path(), &csv);
    assert_eq!(shots.len(), columns.len());
    for ((volts, _), column) in shots.iter().zip(&columns) {
        assert_eq!(volts.len(), column.len());
        for (v, c) in volts.iter().zip(column) {
            assert!((v - c).abs() <= 1e-6 * c.abs().max(1.0), "{v} against {c}");
        }
    }
}

#[test]
fn a_csv_export_reads_back_with_every_sample() {
    let dir = tempfile::tempdir().unwrap();
    let (capture, _) = exported(dir.path());
    let csv = dir.path().join("capture.csv");
    let said = run_ok(
        tprf()
            .arg("export")
            .arg(dir.path().join("capture"))
            .arg("-o")
            .arg(&csv),
    );
    assert!(said.contains("as sigrok CSV"), "{said}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(
        text.lines().any(|l| l == "; Samplerate: 250 MHz"),
        "{text:.300}"
    );
    let back = imported_csv(dir.path(), &csv);
    let tprf::capture::CaptureData::Scope(shots) = &capture.data else {
        panic!("the mock's capture is of scope shots")
    };
    assert_eq!(back.len(), shots.len());
    for ((volts, dt), shot) in back.iter().zip(shots) {
        let original: Vec<f64> = shot.waveform.volts.iter().map(|&v| f64::from(v)).collect();
        assert_eq!(volts, &original, "every sample the same float32");
        assert!((dt - shot.waveform.dt_s).abs() < 1e-18);
    }
}
