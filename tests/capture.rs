//! The capture bundle end to end through the real binary: `tprf mock-scope` on loopback (port 0),
//! `tprf capture` over TCP, `tprf replay` giving back the same bytes, corruption reported
//! precisely, Ctrl-C and a vanished instrument keeping every shot, and pyvisa-py as a client.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tprf::capture::read_capture;

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

/// A `tprf mock-scope` child on a free loopback port, killed when dropped.
struct MockServer {
    child: Child,
    port: u16,
}

impl MockServer {
    fn start(dialect: &str, points: u32) -> MockServer {
        let mut child = tprf()
            .args([
                "mock-scope",
                "--listen",
                "127.0.0.1:0",
                "--dialect",
                dialect,
            ])
            .args(["--points", &points.to_string()])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start tprf mock-scope");
        let stdout = child.stdout.take().expect("piped stdout");
        let mut line = String::new();
        BufReader::new(stdout)
            .read_line(&mut line)
            .expect("the bound port");
        let port = line.trim().parse().expect("a port number on stdout");
        MockServer { child, port }
    }

    fn resource(&self) -> String {
        format!("TCPIP0::127.0.0.1::{}::SOCKET", self.port)
    }
}

impl Drop for MockServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn files_equal(a: &Path, b: &Path, name: &str) {
    let x = std::fs::read(a.join(name)).unwrap();
    let y = std::fs::read(b.join(name)).unwrap();
    assert!(
        x == y,
        "{name} differs between {} and {}",
        a.display(),
        b.display()
    );
}

#[test]
fn capture_over_tcp_then_replay_gives_back_the_same_bytes() {
    let server = MockServer::start("tektronix", 4_000);
    let dir = tempfile::tempdir().unwrap();
    let first = dir.path().join("first");
    let out = tprf()
        .args(["capture", "--device", &server.resource(), "--channel", "1"])
        // 1 us/div: 10 us at the MSO44's 6.25 GSa/s holds the 4 000-point memory.
        .args(["--seconds-per-div", "1e-6"])
        .args(["--shots", "3", "--average", "2", "-o"])
        .arg(&first)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("captured 3 shots of 4000 points"));
    let capture = read_capture(&first).unwrap();
    assert!(capture.manifest.complete());
    assert_eq!(
        capture.scope_manifest().unwrap().instrument.manufacturer,
        "TEKTRONIX"
    );
    assert_eq!(
        capture.scope_manifest().unwrap().settings.unwrap().averages,
        2
    );
    assert_eq!(capture.shots().len(), 3);
    // Over TCP the mock says what it simulated, and the capture's scale is the mock's autoscale.
    let simulated = capture
        .scope_manifest()
        .unwrap()
        .simulated
        .as_ref()
        .expect("the mock's provenance");
    assert_eq!(simulated.sensor.as_deref(), Some("scope-photodiode"));
    assert!(simulated.scope_noise.is_some());
    assert_eq!(
        capture
            .scope_manifest()
            .unwrap()
            .settings
            .unwrap()
            .vertical
            .volts_per_div,
        5e-4
    );

    // Re-export through the replay device, and capture from `replay::` like from any scope.
    let exported = dir.path().join("exported");
    let out = tprf()
        .args(["replay"])
        .arg(&first)
        .arg("--export")
        .arg(&exported)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let recaptured = dir.path().join("recaptured");
    let out = tprf()
        .args(["capture", "--shots", "3", "--device"])
        .arg(format!("replay::{}", first.display()))
        .arg("-o")
        .arg(&recaptured)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for i in 1..=3 {
        for name in [
            format!("waveform-{i:04}.bin"),
            format!("waveform-{i:04}.csv"),
        ] {
            files_equal(&first, &exported, &name);
            files_equal(&first, &recaptured, &name);
        }
    }
    let out = tprf().arg("replay").arg(&first).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("3 of 3 requested, every checksum verified"),
        "{text}"
    );
}

#[test]
fn corruption_is_reported_with_the_file_and_what_is_wrong() {
    let server = MockServer::start("rigol", 1_000);
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good");
    let status = tprf()
        .args([
            "capture",
            "--device",
            &server.resource(),
            // 1 us/div: 12 us at 1 GSa/s, so the 1 000-point memory is the record.
            "--seconds-per-div",
            "1e-6",
            "--shots",
            "2",
            "-o",
        ])
        .arg(&good)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let copy = |name: &str| {
        let target = dir.path().join(name);
        std::fs::create_dir(&target).unwrap();
        for entry in std::fs::read_dir(&good).unwrap() {
            let entry = entry.unwrap();
            std::fs::copy(entry.path(), target.join(entry.file_name())).unwrap();
        }
        target
    };
    let replay_error = |bundle: &Path| {
        let out = tprf().arg("replay").arg(bundle).output().unwrap();
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).to_string()
    };

    let flipped = copy("flipped");
    let mut bytes = std::fs::read(flipped.join("waveform-0002.bin")).unwrap();
    bytes[500] ^= 0x01;
    std::fs::write(flipped.join("waveform-0002.bin"), bytes).unwrap();
    let err = replay_error(&flipped);
    assert!(
        err.contains("waveform-0002.bin") && err.contains("SHA-256"),
        "{err}"
    );

    let cut = copy("cut");
    let csv = std::fs::read(cut.join("waveform-0001.csv")).unwrap();
    std::fs::write(cut.join("waveform-0001.csv"), &csv[..csv.len() / 2]).unwrap();
    let err = replay_error(&cut);
    assert!(
        err.contains("waveform-0001.csv") && err.contains("SHA-256"),
        "{err}"
    );

    let missing = copy("missing");
    std::fs::remove_file(missing.join("waveform-0001.bin")).unwrap();
    let err = replay_error(&missing);
    assert!(err.contains("waveform-0001.bin"), "{err}");

    let manifest = copy("manifest");
    let text = std::fs::read_to_string(manifest.join("capture.json")).unwrap();
    std::fs::write(
        manifest.join("capture.json"),
        text.replacen("\"points\": 1000", "\"points\": \"many\"", 1),
    )
    .unwrap();
    let err = replay_error(&manifest);
    assert!(
        // Located as every JSON error is: `FILE:LINE:COL: at `path`: message`.
        err.contains("capture.json:") && err.contains(": at `shots[0].points`: "),
        "{err}"
    );

    // A manifest cannot point outside its folder.
    let escape = copy("escape");
    let text = std::fs::read_to_string(escape.join("capture.json")).unwrap();
    std::fs::write(
        escape.join("capture.json"),
        text.replacen("\"waveform-0001.bin\"", "\"../../etc/passwd\"", 1),
    )
    .unwrap();
    let err = replay_error(&escape);
    assert!(
        err.contains("expected waveform-0001.csv and waveform-0001.bin"),
        "{err}"
    );

    // A capture already there is never overwritten.
    let out = tprf()
        .args(["capture", "--device", &server.resource(), "-o"])
        .arg(&good)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("already holds a capture"));
}

/// Wait until the capture in `dir` lists at least one shot.
fn wait_for_first_shot(dir: &Path) {
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(60) {
        if let Ok(c) = read_capture(dir)
            && !c.shots().is_empty()
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("no shot recorded in {} within 60 s", dir.display());
}

#[cfg(unix)]
#[test]
fn ctrl_c_and_a_vanished_instrument_keep_every_shot_taken() {
    let dir = tempfile::tempdir().unwrap();
    // Ctrl-C (SIGINT) in the middle of a long capture.
    let server = MockServer::start("keysight", 400_000);
    let bundle = dir.path().join("interrupted");
    let capture = tprf()
        .args([
            "capture",
            "--device",
            &server.resource(),
            "--shots",
            "100000",
            "-o",
        ])
        .arg(&bundle)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_first_shot(&bundle);
    let sent = Command::new("kill")
        .args(["-INT", &capture.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let out = capture.wait_with_output().unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("interrupted"), "{stderr}");
    let kept = read_capture(&bundle).unwrap();
    assert!(!kept.manifest.complete());
    assert!(
        kept.manifest
            .interruption()
            .unwrap_or("")
            .contains("Ctrl-C")
    );
    assert!(!kept.shots().is_empty() && kept.shots().len() < 100_000);
    drop(server);

    // The instrument goes away mid-capture.
    let mut server = MockServer::start("siglent", 400_000);
    let bundle = dir.path().join("vanished");
    let capture = tprf()
        .args([
            "capture",
            "--device",
            &server.resource(),
            "--shots",
            "100000",
            "-o",
        ])
        .arg(&bundle)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_first_shot(&bundle);
    let _ = server.child.kill();
    let out = capture.wait_with_output().unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("complete: false") && stderr.contains("127.0.0.1"),
        "{stderr}"
    );
    let kept = read_capture(&bundle).unwrap();
    assert!(!kept.manifest.complete());
    assert!(!kept.shots().is_empty());
    // No temporary file is left that could pass for data.
    for entry in std::fs::read_dir(&bundle).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().to_string();
        assert!(
            name == "capture.json" || name.starts_with("waveform-") || name.starts_with('.'),
            "{name}"
        );
    }
}

#[test]
fn the_mock_listens_beyond_loopback_only_when_told() {
    let out = tprf()
        .args(["mock-scope", "--listen", "0.0.0.0:0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--allow-remote"));
}

/// Needs python3 with pyvisa and pyvisa-py, which `cargo test` cannot install: ignored by default
/// (so a developer without them sees it as ignored, not passed), and when run it fails if they
/// are missing. `.ci/run` installs them and runs it with `--ignored`.
#[test]
#[ignore = "needs python3 with pyvisa and pyvisa-py (pip install pyvisa pyvisa-py); run with --ignored"]
fn pyvisa_reads_the_identity_and_the_same_waveform_bytes() {
    let server = MockServer::start("rigol", 300_000);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/pyvisa_client.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(server.port.to_string())
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run python3 ({e}): this test needs python3 with pyvisa")
        });
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_ne!(
        out.status.code(),
        Some(77),
        "pyvisa is missing: {}",
        stdout.trim()
    );
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert!(
        report["identity"]
            .as_str()
            .unwrap()
            .starts_with("RIGOL TECHNOLOGIES,DS1054Z")
    );
    assert_eq!(report["points"], 300_000);
    assert_eq!(report["received"], 300_000);
    // Each connection gets a fresh scope whose first shot is the same: tprf's own driver on a
    // second connection must read exactly the bytes pyvisa read, and the same peak.
    let options = tprf::open::ConnectOptions::default();
    let mut c = tprf::open::connect(&server.resource(), &options).unwrap();
    // The client set 0.5 ms/div (and left the delay at the mock's power-on 20 ns): the same here.
    c.scope
        .set_timebase(&tprf::device::scope::Timebase {
            seconds_per_div: 5e-4,
            delay_s: 20e-9,
        })
        .unwrap();
    let w = c.scope.acquire(1, Duration::from_secs(5)).unwrap();
    use sha2::Digest;
    let digest: String = sha2::Sha256::digest(&w.raw)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(report["sha256"].as_str().unwrap(), digest);
    let peak = w.volts.iter().cloned().fold(f32::MIN, f32::max);
    assert!((report["peak_v"].as_f64().unwrap() - f64::from(peak)).abs() < 1e-6);
}

#[test]
fn a_simulated_capture_records_its_scene_and_sensor_model() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("sim");
    let out = tprf()
        .args([
            "capture",
            "--device",
            "mock::siglent",
            "--points",
            "2000",
            "--shots",
            "2",
        ])
        .arg("-o")
        .arg(&bundle)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let capture = read_capture(&bundle).unwrap();
    let simulated = capture
        .scope_manifest()
        .unwrap()
        .simulated
        .as_ref()
        .expect("scene and sensor recorded");
    assert!(simulated.scene.contains("plane.json"));
    assert_eq!(simulated.scene_sha256.len(), 64);
    // The default front end is the sensor model's preset, not the mock's small model.
    assert_eq!(simulated.sensor.as_deref(), Some("scope-photodiode"));
    assert_eq!(simulated.signal_model, None);
    assert!(simulated.scope_noise.is_some());
    assert_eq!(capture.scope_manifest().unwrap().resource, "mock::siglent");
    // Two shots, two noise draws of the same light.
    assert_ne!(
        capture.shots()[0].waveform.raw,
        capture.shots()[1].waveform.raw
    );
}

/// One line of a raw SCPI reply.
fn read_reply_line(reader: &mut impl BufRead) -> String {
    let mut line = String::new();
    reader.read_line(&mut line).unwrap();
    line.trim().to_string()
}

/// Needs Debian's sigrok-cli, which `cargo test` cannot install: ignored by default, and when
/// run it fails if sigrok-cli is missing. `.ci/run` installs it and runs it with `--ignored`.
#[test]
#[ignore = "needs sigrok-cli (apt-get install sigrok-cli); run with --ignored"]
fn sigrok_cli_captures_a_frame_whose_values_are_the_mocks_own() {
    use std::io::{Read, Write};
    let server = MockServer::start("rigol", 10_000);
    let conn = format!("rigol-ds:conn=tcp-raw/127.0.0.1/{}", server.port);
    let out = Command::new("sigrok-cli")
        .args(["-d", &conn, "--frames", "1", "-O", "csv"])
        .output()
        .unwrap_or_else(|e| panic!("cannot run sigrok-cli ({e}): apt-get install sigrok-cli"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("Channels (1/4): CH1"), "{stdout}");
    // libsigrok's CSV writes one value per line after the channel's unit; the frame's other
    // lines (comments, `FRAME-END`, the `V` header) are not numbers.
    let values: Vec<f64> = stdout
        .lines()
        .filter_map(|l| l.trim().parse::<f64>().ok())
        .collect();
    // libsigrok reads the DS1000Z's live (screen) waveform: 1200 points.
    assert_eq!(values.len(), 1200, "{stdout}\n{stderr}");

    // The mock's own record of that frame: a fresh connection's first shot is the same one
    // (each connection gets a fresh scope), read as the scope sends it, with its own scale.
    let stream = std::net::TcpStream::connect(("127.0.0.1", server.port)).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut writer = stream.try_clone().unwrap();
    let mut reader = BufReader::new(stream);
    writer
        .write_all(
            b":WAV:SOUR CHAN1\n:WAV:MODE NORM\n:WAV:FORM BYTE\n:WAV:YINC?\n:WAV:YOR?\n:WAV:YREF?\n",
        )
        .unwrap();
    let y_increment: f64 = read_reply_line(&mut reader).parse().unwrap();
    let y_origin: f64 = read_reply_line(&mut reader).parse().unwrap();
    let y_reference: f64 = read_reply_line(&mut reader).parse().unwrap();
    writer.write_all(b":WAV:DATA?\n").unwrap();
    let mut header = [0u8; 11];
    reader.read_exact(&mut header).unwrap();
    assert_eq!(&header[..2], b"#9");
    let length: usize = std::str::from_utf8(&header[2..]).unwrap().parse().unwrap();
    let mut codes = vec![0u8; length];
    reader.read_exact(&mut codes).unwrap();
    assert_eq!(codes.len(), 1200);
    let mut differing = 0;
    for (i, (&code, &v)) in codes.iter().zip(&values).enumerate() {
        let expected = (f64::from(code) - y_origin - y_reference) * y_increment;
        // sigrok's CSV prints a float32 with a few digits: well within a tenth of a code.
        if (v - expected).abs() > y_increment / 10.0 {
            differing += 1;
            eprintln!("point {i}: sigrok {v}, mock code {code} = {expected} V");
        }
    }
    assert_eq!(differing, 0, "of 1200 points");
    // And the frame is not flat: the pulse is in it.
    let (lo, hi) = codes
        .iter()
        .fold((u8::MAX, 0), |(lo, hi), &c| (lo.min(c), hi.max(c)));
    assert!(hi - lo > 10, "codes {lo}..{hi}");
}

/// The instrument's error queue after each shot: an entry that says nothing about the record
/// (-310, device-specific) is kept in `capture.json` and the capture goes on; one that says a
/// command was not carried out (-222, execution) stops it, kept in `capture.json` too.
#[test]
fn an_instrument_error_after_a_shot_is_recorded_or_refuses_the_capture() {
    let dir = tempfile::tempdir().unwrap();
    for dialect in ["rigol", "siglent", "keysight", "tektronix"] {
        for (message, refuses) in [
            ("-310,\"System error; injected\"", false),
            ("-222,\"Data out of range; injected\"", true),
        ] {
            let mut child = tprf()
                .args([
                    "mock-scope",
                    "--listen",
                    "127.0.0.1:0",
                    "--dialect",
                    dialect,
                ])
                .args(["--points", "1000", "--error-after-shot"])
                .arg(format!("2:{message}"))
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            let mut line = String::new();
            BufReader::new(child.stdout.take().unwrap())
                .read_line(&mut line)
                .unwrap();
            let server = MockServer {
                child,
                port: line.trim().parse().unwrap(),
            };
            let bundle = dir.path().join(format!("{dialect}-{refuses}"));
            let out = tprf()
                .args([
                    "capture",
                    "--device",
                    &server.resource(),
                    "--shots",
                    "3",
                    "-o",
                ])
                .arg(&bundle)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            let text = std::fs::read_to_string(bundle.join("capture.json")).unwrap();
            let manifest: serde_json::Value = serde_json::from_str(&text).unwrap();
            let errors = manifest["instrument_errors"].as_array().unwrap();
            assert_eq!(errors.len(), 1, "{dialect}: {text}");
            assert_eq!(errors[0]["after_shot"], 2, "{dialect}");
            assert_eq!(errors[0]["message"], message, "{dialect}");
            let kept = read_capture(&bundle).unwrap();
            if refuses {
                assert!(!out.status.success(), "{dialect}: {stderr}");
                assert!(stderr.contains("-222"), "{dialect}: {stderr}");
                assert!(!kept.manifest.complete(), "{dialect}");
                assert!(kept.manifest.interruption().unwrap().contains("-222"));
                // The shot the error came with is not kept; the one before it is.
                assert_eq!(kept.shots().len(), 1, "{dialect}");
            } else {
                assert!(out.status.success(), "{dialect}: {stderr}");
                assert!(kept.manifest.complete(), "{dialect}");
                assert_eq!(kept.shots().len(), 3, "{dialect}");
            }
        }
    }
}

/// `--time` ends a capture after a duration, complete, with the shots it took; a setting the
/// instrument cannot take is refused before anything is captured, naming the limit.
#[test]
fn a_timed_capture_ends_complete_and_an_impossible_time_base_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let server = MockServer::start("rigol", 1_000);
    let bundle = dir.path().join("timed");
    let started = Instant::now();
    let out = tprf()
        .args([
            "capture",
            "--device",
            &server.resource(),
            "--time",
            "1",
            "-o",
        ])
        .arg(&bundle)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(started.elapsed() >= Duration::from_secs(1));
    let kept = read_capture(&bundle).unwrap();
    assert!(kept.manifest.complete());
    assert!(kept.shots().len() > 1, "{} shots", kept.shots().len());
    let text = std::fs::read_to_string(bundle.join("capture.json")).unwrap();
    let manifest: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(manifest["shots_requested"], kept.shots().len());

    let refused = dir.path().join("refused");
    let out = tprf()
        .args(["capture", "--device", &server.resource()])
        .args(["--seconds-per-div", "1e3", "-o"])
        .arg(&refused)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("DS1054Z is at most 50 s/div"), "{stderr}");
    assert!(!refused.join("capture.json").exists());
}

/// A mock's memory depth is its instrument's: deeper is refused naming the instrument's own
/// (it was clamped silently before), as deep is taken.
#[test]
fn a_memory_depth_beyond_the_mocks_instrument_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    for (device, points, limit) in [
        (
            "mock::siglent-sds",
            "14000001",
            "a SDS1202X-E records 1 to 14000000 points",
        ),
        (
            "mock::keysight-infiniivision",
            "4000001",
            "a DSOX3024T records 1 to 4000000 points",
        ),
    ] {
        let refused = dir.path().join(device.replace("::", "-"));
        let out = tprf()
            .args(["capture", "--device", device, "--points", points, "-o"])
            .arg(&refused)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{stderr}");
        assert!(stderr.contains(limit), "{device}: {stderr}");
        assert!(!refused.join("capture.json").exists());
    }
}

/// `--continuous` captures until Ctrl-C, which then ends it complete with every shot taken.
#[cfg(unix)]
#[test]
fn a_continuous_capture_ends_complete_at_ctrl_c() {
    let dir = tempfile::tempdir().unwrap();
    let server = MockServer::start("tektronix", 1_000);
    let bundle = dir.path().join("continuous");
    let capture = tprf()
        .args([
            "capture",
            "--device",
            &server.resource(),
            "--continuous",
            "-o",
        ])
        .arg(&bundle)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_first_shot(&bundle);
    let sent = Command::new("kill")
        .args(["-INT", &capture.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let out = capture.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("Ctrl-C: the capture ends with"), "{stderr}");
    let kept = read_capture(&bundle).unwrap();
    assert!(kept.manifest.complete());
    assert!(!kept.shots().is_empty());
    let text = std::fs::read_to_string(bundle.join("capture.json")).unwrap();
    let manifest: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(manifest["shots_requested"], kept.shots().len());
}

/// Issue 14 part 5: `capture`'s default time base gives a record a user can work with (the
/// DS1054Z's screen at 1 GSa/s: 12 div x 50 ns = 600 points), and a zoomed-in one that is short
/// says so and how to get more.
#[test]
fn a_default_capture_records_a_useful_record() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &[&str]| {
        let out = tprf()
            .args(["capture", "--device", "mock::rigol-ds1000z"])
            .args(extra)
            .arg("-o")
            .arg(dir.path().join(name))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let capture = read_capture(&dir.path().join(name)).unwrap();
        (capture, String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let (default, said) = run("default", &[]);
    let shot = &default.scope_manifest().unwrap().shots[0];
    assert_eq!(shot.points, 600);
    assert!(
        (shot.sample_rate_hz - 1e9).abs() < 1.0,
        "{}",
        shot.sample_rate_hz
    );
    assert!(!said.contains("points per shot"), "{said}");
    let (zoomed, said) = run("zoomed", &["--seconds-per-div", "5e-9"]);
    assert_eq!(zoomed.scope_manifest().unwrap().shots[0].points, 60);
    assert!(said.contains("note: 60 points per shot"), "{said}");
}
