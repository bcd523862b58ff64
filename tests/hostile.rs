//! Hostile inputs and races through the real binary (and the capture writer in process): planted
//! links at temporary names, concurrent writers, a disk that fills, signals mid-write or
//! mid-capture, inputs that are FIFOs, devices or sockets, bundles made of links or holding
//! values that cannot be true, a capture folder that cannot be used, and meshes that are cut
//! short or hold NaN. Every case must end in a clear error or a correct result, never a hang, a
//! panic, unbounded memory or a file outside its target touched.
//!
//! Each run of the binary is bounded: `ulimit -v` (address space, so a read that grows without
//! end fails instead of taking the machine) and a wall-clock deadline after which it is killed
//! and the case fails.
#![cfg(unix)]

use std::ffi::OsStr;
use std::io::Read;
use std::os::unix::fs::symlink;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const TPRF: &str = env!("CARGO_BIN_EXE_tprf");
/// Address space for one run: far above what any case needs (about 0.3 GiB measured for a
/// capture), far below what an unbounded read would take.
const MEMORY_KIB: u64 = 2 * 1024 * 1024;
const DEADLINE: Duration = Duration::from_secs(30);

fn repo(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// How a bounded run of the binary ended.
#[derive(Debug)]
struct Ran {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    timed_out: bool,
}

impl Ran {
    /// Ended by itself with `code`, not a signal or the deadline.
    fn assert_code(&self, code: i32) -> &Self {
        assert!(!self.timed_out, "timed out after {DEADLINE:?}: {self:?}");
        assert_eq!(self.code, Some(code), "{self:?}");
        self
    }

    fn assert_stderr_has(&self, words: &[&str]) -> &Self {
        for w in words {
            assert!(self.stderr.contains(w), "stderr lacks {w:?}: {self:?}");
        }
        self
    }
}

/// Options of a bounded run: extra shell set-up before the binary starts.
struct Limits {
    /// `ulimit -f` in 512-byte blocks: writes past it fail (EFBIG), as on a full disk.
    file_blocks: Option<u64>,
}

const PLAIN: Limits = Limits { file_blocks: None };

fn run_in(dir: &Path, args: &[&OsStr], limits: &Limits) -> Ran {
    let mut setup = format!("ulimit -v {MEMORY_KIB}; ");
    if let Some(blocks) = limits.file_blocks {
        // Ignored, SIGXFSZ does not kill the process: the write fails and tprf must say so.
        setup.push_str(&format!("trap '' XFSZ; ulimit -f {blocks}; "));
    }
    setup.push_str("exec \"$0\" \"$@\"");
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(setup)
        .arg(TPRF)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let out_thread = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let err_thread = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let started = Instant::now();
    let (status, timed_out) = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break (status, false);
        }
        if started.elapsed() > DEADLINE {
            let _ = child.kill();
            break (child.wait().unwrap(), true);
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Ran {
        code: status.code(),
        stdout: out_thread.join().unwrap(),
        stderr: err_thread.join().unwrap(),
        timed_out,
    }
}

fn run(dir: &Path, args: &[&str]) -> Ran {
    let args: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
    run_in(dir, &args, &PLAIN)
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn mkfifo(path: &Path) {
    let status = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(status.success(), "mkfifo {}", path.display());
}

/// A small render of the plane (a few thousand paths, under a second).
const QUICK: [&str; 4] = ["--samples", "2000", "--max-bounces", "1"];

fn quick_render(dir: &Path, output: &str) -> Ran {
    let plane = repo("scenes/plane.json");
    let mut args = vec!["render", plane.to_str().unwrap(), "-o", output];
    args.extend(QUICK);
    run(dir, &args)
}

// ---- 1. Outputs -------------------------------------------------------------------------------

#[test]
fn a_link_planted_at_the_old_temporary_name_does_not_redirect_a_render() {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "precious\n").unwrap();
    symlink(&victim, dir.path().join("out.csv.partial")).unwrap();
    quick_render(dir.path(), "out.csv").assert_code(0);
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious\n");
    let csv = std::fs::read_to_string(dir.path().join("out.csv")).unwrap();
    assert!(csv.starts_with("t_start_s,t_end_s,total,"), "{csv:.200}");
}

#[test]
fn a_link_planted_at_a_capture_files_temporary_name_does_not_redirect_it() {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "precious\n").unwrap();
    // Every name a writer in this process could predict: the fixed ones earlier versions used.
    let pid = std::process::id();
    for planted in [
        format!(".waveform-0001.bin.partial-{pid}"),
        "waveform-0001.bin.partial".to_string(),
        ".waveform-0001.bin.partial".to_string(),
    ] {
        symlink(&victim, dir.path().join(planted)).unwrap();
    }
    tprf::capture::write_file_atomically(dir.path(), "waveform-0001.bin", b"shot bytes").unwrap();
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious\n");
    assert_eq!(
        std::fs::read(dir.path().join("waveform-0001.bin")).unwrap(),
        b"shot bytes"
    );
}

#[test]
fn concurrent_writers_to_one_file_each_rename_a_whole_file() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("capture.json");
    std::fs::write(&target, vec![b'0'; 1 << 18]).unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    // A reader that looks at the file all along: every version it sees must be one writer's.
    let reader = {
        let (target, stop) = (target.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut seen = 0;
            while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                let bytes = std::fs::read(&target).unwrap();
                assert_eq!(bytes.len(), 1 << 18, "a file of the wrong length");
                assert!(bytes.iter().all(|&b| b == bytes[0]), "a spliced file");
                seen += 1;
            }
            seen
        })
    };
    let writers: Vec<_> = (0..4u8)
        .map(|w| {
            let dir = dir.path().to_path_buf();
            std::thread::spawn(move || {
                for _ in 0..25 {
                    tprf::capture::write_file_atomically(
                        &dir,
                        "capture.json",
                        &vec![b'a' + w; 1 << 18],
                    )
                    .unwrap();
                }
            })
        })
        .collect();
    for w in writers {
        w.join().expect("every write succeeds");
    }
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    assert!(reader.join().expect("no spliced file seen") > 0);
    let bytes = std::fs::read(&target).unwrap();
    assert!((b'a'..=b'd').contains(&bytes[0]) && bytes.iter().all(|&b| b == bytes[0]));
    assert_eq!(names_in(dir.path()), ["capture.json"]);
}

#[test]
fn a_render_that_cannot_finish_writing_keeps_the_old_output_and_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("out.csv"), "old\n").unwrap();
    let plane = repo("scenes/plane.json");
    let mut args = vec!["render", plane.to_str().unwrap(), "-o", "out.csv"];
    args.extend(QUICK);
    let args: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
    // 4 KiB of file: the CSV (220 rows) does not fit, as on a disk that fills.
    let ran = run_in(
        dir.path(),
        &args,
        &Limits {
            file_blocks: Some(8),
        },
    );
    ran.assert_code(1).assert_stderr_has(&["out.csv"]);
    assert_eq!(names_in(dir.path()), ["out.csv"]);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.csv")).unwrap(),
        "old\n"
    );
}

#[test]
fn a_measurement_that_cannot_be_written_keeps_the_old_one_and_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    quick_render(dir.path(), "t.json").assert_code(0);
    std::fs::write(dir.path().join("m.csv"), "old\n").unwrap();
    std::fs::write(dir.path().join("m.sensor.json"), "old\n").unwrap();
    let args: Vec<&OsStr> = [
        "sense",
        "t.json",
        "--sensor",
        "scope-photodiode",
        "-o",
        "m.csv",
    ]
    .iter()
    .map(OsStr::new)
    .collect();
    // t.json is read, not written: the limit only stops the outputs.
    let ran = run_in(
        dir.path(),
        &args,
        &Limits {
            file_blocks: Some(2),
        },
    );
    ran.assert_code(1).assert_stderr_has(&["m.csv"]);
    assert_eq!(names_in(dir.path()), ["m.csv", "m.sensor.json", "t.json"]);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("m.csv")).unwrap(),
        "old\n"
    );
}

#[test]
fn sigterm_during_a_render_removes_its_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let plane = repo("scenes/plane.json");
    // Billions of paths: minutes of work, stopped long before.
    let mut child = Command::new(TPRF)
        .args(["render", plane.to_str().unwrap(), "-o", "out.json"])
        .args(["--samples", "100000000000", "--yes", "--threads", "1"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    // The temporary output is created before the render starts.
    while names_in(dir.path()).is_empty() {
        assert!(started.elapsed() < DEADLINE, "no temporary output");
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    let sent = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let deadline = Instant::now() + DEADLINE;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("still running after SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    assert_eq!(status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert_eq!(names_in(dir.path()), Vec::<String>::new());
}

/// Run tprf with `args` in a folder where a link named `NAME.partial` points at a file the user
/// values, until it has written the file `name` it was asked for; the valued file must be
/// untouched. Returns what was written.
fn written_past_a_planted_link(args: &[&str], name: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "precious\n").unwrap();
    symlink(&victim, dir.path().join(format!("{name}.partial"))).unwrap();
    let mut child = Command::new(TPRF)
        .args(args)
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let written = dir.path().join(name);
    let started = Instant::now();
    while !written.exists() && started.elapsed() < DEADLINE {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious\n");
    std::fs::read_to_string(&written).unwrap()
}

#[test]
fn a_link_planted_at_the_port_files_temporary_name_does_not_redirect_it() {
    let port = written_past_a_planted_link(
        &[
            "mock-scope",
            "--listen",
            "127.0.0.1:0",
            "--port-file",
            "port",
        ],
        "port",
    );
    assert!(port.trim().parse::<u16>().is_ok_and(|p| p > 0), "{port:?}");
}

/// Outputs that name a FIFO, a device or a socket (or a link to one) are refused at once, before
/// the render or the sensing starts, and left as they were: opening a FIFO to write blocks until
/// something reads it (the render hung), and renaming over a device replaces it.
#[test]
fn outputs_that_are_fifos_or_devices_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    quick_render(d, "t.json").assert_code(0);
    mkfifo(&d.join("fifo.csv"));
    symlink("/dev/null", d.join("null.csv")).unwrap();
    let socket = std::os::unix::net::UnixListener::bind(d.join("sock.csv")).unwrap();
    let plane = repo("scenes/plane.json");
    let plane = plane.to_str().unwrap();
    // Billions of paths: had it started, the render would run past the deadline.
    let huge = ["--samples", "100000000000", "--yes"];
    for (output, kind) in [
        ("fifo.csv", "a FIFO"),
        ("null.csv", "a character device (it links to /dev/null)"),
        ("sock.csv", "a socket"),
    ] {
        let mut args = vec!["render", plane, "-o", output];
        args.extend(huge);
        run(d, &args).assert_code(1).assert_stderr_has(&[
            output,
            "(-o)",
            kind,
            "not a regular file",
        ]);
        let mut args = vec!["render", plane, "--sensor", "scope-photodiode"];
        args.extend(["--measurement", output]);
        args.extend(huge);
        run(d, &args)
            .assert_code(1)
            .assert_stderr_has(&[output, "--measurement", kind]);
        run(
            d,
            &[
                "sense",
                "t.json",
                "--sensor",
                "scope-photodiode",
                "-o",
                output,
            ],
        )
        .assert_code(1)
        .assert_stderr_has(&[output, kind]);
    }
    // The sidecar beside a measurement too.
    mkfifo(&d.join("m.sensor.json"));
    run(
        d,
        &[
            "sense",
            "t.json",
            "--sensor",
            "scope-photodiode",
            "-o",
            "m.csv",
        ],
    )
    .assert_code(1)
    .assert_stderr_has(&["m.sensor.json", "sidecar", "a FIFO"]);
    // The mock scope's port file, written through the one writer as the port is bound.
    mkfifo(&d.join("port"));
    run(
        d,
        &[
            "mock-scope",
            "--listen",
            "127.0.0.1:0",
            "--port-file",
            "port",
        ],
    )
    .assert_code(1)
    .assert_stderr_has(&["port", "a FIFO"]);
    use std::os::unix::fs::FileTypeExt;
    let kind = |name: &str| std::fs::symlink_metadata(d.join(name)).unwrap().file_type();
    for fifo in ["fifo.csv", "m.sensor.json", "port"] {
        assert!(kind(fifo).is_fifo(), "{fifo} was replaced");
    }
    assert!(kind("null.csv").is_symlink() && kind("sock.csv").is_socket());
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    drop(socket);
    assert_eq!(
        names_in(d),
        [
            "fifo.csv",
            "m.sensor.json",
            "null.csv",
            "port",
            "sock.csv",
            "t.json"
        ]
    );
}

#[test]
fn a_link_planted_at_the_rig_path_files_temporary_name_does_not_redirect_it() {
    let pty = written_past_a_planted_link(&["mock-rig", "--text", "--path-file", "pty"], "pty");
    assert!(pty.starts_with("/dev/"), "{pty:?}");
}

// ---- 2. Inputs that are not regular files ---------------------------------------------------

/// A scene whose only shape is the mesh `file` (relative to the scene).
fn mesh_scene(dir: &Path, name: &str, file: &str) -> PathBuf {
    let plane = std::fs::read_to_string(repo("scenes/plane.json")).unwrap();
    let quad = plane
        .lines()
        .find(|l| l.contains("\"type\": \"quad\""))
        .unwrap()
        .trim()
        .trim_end_matches(',');
    let text = plane.replacen(
        quad,
        &format!(r#"{{ "type": "mesh", "file": "{file}", "material": "paper" }}"#),
        1,
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

const TRIANGLE_OBJ: &str = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";

#[test]
fn inputs_that_are_not_regular_files_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    mkfifo(&d.join("fifo.json"));
    mkfifo(&d.join("fifo.obj"));
    symlink("/dev/zero", d.join("zero.json")).unwrap();
    symlink("/dev/zero", d.join("zero.obj")).unwrap();
    symlink("/dev/urandom", d.join("random.stl")).unwrap();
    let _socket = std::os::unix::net::UnixListener::bind(d.join("socket.json")).unwrap();
    mesh_scene(d, "fifo-mesh.json", "fifo.obj");
    mesh_scene(d, "zero-mesh.json", "zero.obj");
    mesh_scene(d, "random-mesh.json", "random.stl");
    quick_render(d, "t.json").assert_code(0);
    std::fs::create_dir(d.join("fifo-bundle")).unwrap();
    mkfifo(&d.join("fifo-bundle/capture.json"));

    let cases: [(&[&str], &str, &str); 9] = [
        (&["check", "fifo.json"], "fifo.json", "FIFO"),
        (&["check", "zero.json"], "zero.json", "character device"),
        (&["check", "socket.json"], "socket.json", "socket"),
        (&["check", "fifo-mesh.json"], "fifo.obj", "FIFO"),
        (&["check", "zero-mesh.json"], "zero.obj", "character device"),
        (
            &["check", "random-mesh.json"],
            "random.stl",
            "character device",
        ),
        (
            &["sense", "t.json", "--sensor", "fifo.json", "-o", "-"],
            "fifo.json",
            "FIFO",
        ),
        (
            &[
                "sense",
                "fifo.json",
                "--sensor",
                "scope-photodiode",
                "-o",
                "-",
            ],
            "fifo.json",
            "FIFO",
        ),
        (&["replay", "fifo-bundle"], "capture.json", "FIFO"),
    ];
    for (args, file, kind) in cases {
        let ran = run(d, args);
        assert!(!ran.timed_out, "{args:?} hung: {ran:?}");
        assert!(
            matches!(ran.code, Some(1) | Some(3)),
            "{args:?} did not end with an error of its own: {ran:?}"
        );
        assert!(
            ran.stderr.contains(file) && ran.stderr.contains(kind),
            "{args:?}: the error does not name {file} as a {kind}: {}",
            ran.stderr
        );
    }
}

// ---- 3. Bundles stay inside themselves --------------------------------------------------------

/// A two-shot capture from the built-in mock, made once per test in `dir/name`.
fn bundle(dir: &Path, name: &str) -> PathBuf {
    run(
        dir,
        &[
            "capture",
            "--device",
            "mock::siglent",
            "--points",
            "2000",
            "--shots",
            "2",
            "-o",
            name,
        ],
    )
    .assert_code(0);
    dir.join(name)
}

fn copy_bundle(from: &Path, to: &Path) -> PathBuf {
    std::fs::create_dir(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
    }
    to.to_path_buf()
}

fn edit_manifest(bundle: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let path = bundle.join("capture.json");
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut doc);
    std::fs::write(&path, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
}

#[test]
fn bundle_files_that_are_links_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = bundle(d, "good");
    // A bundle made of links to another: it "verified" before.
    std::fs::create_dir(d.join("links")).unwrap();
    for name in names_in(&good) {
        symlink(good.join(&name), d.join("links").join(&name)).unwrap();
    }
    run(d, &["replay", "links"])
        .assert_code(3)
        .assert_stderr_has(&["symbolic link"]);
    // One data file linked to a copy outside the bundle.
    let outside = copy_bundle(&good, &d.join("outside"));
    let one = copy_bundle(&good, &d.join("one-link"));
    std::fs::remove_file(one.join("waveform-0002.csv")).unwrap();
    symlink(
        outside.join("waveform-0002.csv"),
        one.join("waveform-0002.csv"),
    )
    .unwrap();
    run(d, &["replay", "one-link"])
        .assert_code(3)
        .assert_stderr_has(&["waveform-0002.csv", "symbolic link"]);
    let ran = run(d, &["replay", "one-link", "--export", "exported"]);
    ran.assert_code(3).assert_stderr_has(&["waveform-0002.csv"]);
    assert!(!d.join("exported").exists());
}

#[test]
fn a_bin_file_longer_than_its_points_is_refused_without_reading_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    bundle(d, "huge");
    // 16 GiB of holes: reading it would take the memory limit and minutes.
    std::fs::OpenOptions::new()
        .write(true)
        .open(d.join("huge/waveform-0001.bin"))
        .unwrap()
        .set_len(16 << 30)
        .unwrap();
    let started = Instant::now();
    run(d, &["replay", "huge"])
        .assert_code(3)
        .assert_stderr_has(&["waveform-0001.bin", "bytes"]);
    assert!(
        started.elapsed() < Duration::from_secs(10),
        "{:?}",
        started.elapsed()
    );
}

#[test]
fn values_that_cannot_be_true_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = bundle(d, "good");
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, Edit, &str); 5] = [
        (
            "rate0",
            |m| m["shots"][0]["sample_rate_hz"] = 0.0.into(),
            "sample_rate_hz",
        ),
        (
            "dt",
            |m| {
                let dt = m["shots"][0]["dt_s"].as_f64().unwrap();
                m["shots"][0]["dt_s"] = (dt * 3.0).into();
            },
            "dt_s",
        ),
        (
            "formula",
            |m| {
                m["shots"][0]["formula"] = serde_json::json!({
                    "vendor": "rigol", "y_increment": 0.01, "y_origin": 0.0, "y_reference": 0.0
                })
            },
            "formula",
        ),
        (
            "instrument",
            |m| m["instrument"]["model"] = "x".repeat(1 << 20).into(),
            "instrument",
        ),
        (
            "preamble",
            |m| m["shots"][1]["preamble"] = "p".repeat(4 << 20).into(),
            "preamble",
        ),
    ];
    for (name, edit, field) in cases {
        let copy = copy_bundle(&good, &d.join(name));
        edit_manifest(&copy, edit);
        let ran = run(d, &["replay", name]);
        assert_eq!(ran.code, Some(3), "{name}: {ran:?}");
        assert!(
            ran.stderr.contains("capture.json") && ran.stderr.contains(field),
            "{name}: {}",
            ran.stderr
        );
    }
}

#[test]
fn unlisted_and_temporary_files_in_a_bundle_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let b = bundle(d, "b");
    // A shot written but not yet recorded when the capture was killed, and a writer's leftover.
    std::fs::copy(b.join("waveform-0002.csv"), b.join("waveform-0003.csv")).unwrap();
    std::fs::write(b.join(".capture.json.partial-4242"), "{").unwrap();
    let ran = run(d, &["replay", "b"]);
    ran.assert_code(0).assert_stderr_has(&[
        "waveform-0003.csv",
        "not listed",
        ".capture.json.partial-4242",
    ]);
    let ran = run(d, &["replay", "b", "--json"]);
    ran.assert_code(0);
    let doc: serde_json::Value = serde_json::from_str(&ran.stdout).unwrap();
    assert_eq!(
        doc["unlisted_files"],
        serde_json::json!(["waveform-0003.csv"])
    );
    assert_eq!(
        doc["temporary_files"],
        serde_json::json!([".capture.json.partial-4242"])
    );
}

/// The good bundle cut to its first shot and marked interrupted.
fn interrupted(good: &Path, to: &Path) -> PathBuf {
    let b = copy_bundle(good, to);
    std::fs::remove_file(b.join("waveform-0002.csv")).unwrap();
    std::fs::remove_file(b.join("waveform-0002.bin")).unwrap();
    edit_manifest(&b, |m| {
        m["shots"].as_array_mut().unwrap().truncate(1);
        m["complete"] = false.into();
        m["interruption"] = "interrupted by Ctrl-C after 1 of 2 shots".into();
    });
    b
}

#[test]
fn an_incomplete_or_empty_bundle_fails_replay_unless_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = bundle(d, "good");
    interrupted(&good, &d.join("cut"));
    let empty = copy_bundle(&good, &d.join("empty"));
    for name in [
        "waveform-0001.csv",
        "waveform-0001.bin",
        "waveform-0002.csv",
        "waveform-0002.bin",
    ] {
        std::fs::remove_file(empty.join(name)).unwrap();
    }
    edit_manifest(&empty, |m| {
        m["shots"] = serde_json::json!([]);
        m["complete"] = false.into();
    });
    run(d, &["replay", "cut"])
        .assert_code(5)
        .assert_stderr_has(&["incomplete", "1 of 2", "--accept-incomplete"]);
    run(d, &["replay", "empty"])
        .assert_code(5)
        .assert_stderr_has(&["no shots"]);
    let ran = run(d, &["replay", "cut", "--accept-incomplete"]);
    ran.assert_code(0);
    assert!(
        ran.stdout.contains("shots      1 of 2 requested"),
        "{}",
        ran.stdout
    );
    run(d, &["replay", "good"]).assert_code(0);
}

#[test]
fn export_of_an_interrupted_capture_keeps_what_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = bundle(d, "good");
    interrupted(&good, &d.join("cut"));
    run(
        d,
        &["replay", "cut", "--export", "again", "--accept-incomplete"],
    )
    .assert_code(0);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("again/capture.json")).unwrap())
            .unwrap();
    assert_eq!(doc["complete"], false);
    assert_eq!(doc["shots_requested"], 2);
    assert_eq!(doc["shots"].as_array().unwrap().len(), 1);
    assert_eq!(
        doc["interruption"],
        "interrupted by Ctrl-C after 1 of 2 shots"
    );
    // The export is itself a bundle that replays as incomplete.
    run(d, &["replay", "again"]).assert_code(5);
}

/// A TMF882x text log of `frames` frames (address 65, small counts), as the ams driver prints it.
fn ams_log(frames: usize) -> Vec<String> {
    use tprf::import::ams_text::{BINS, OBJ_FIELDS, encode_frame};
    let mut obj = [0u64; OBJ_FIELDS - 1];
    obj[0] = 65;
    let mut lines = Vec::new();
    for f in 0..frames {
        obj[1] = f as u64;
        let zones = vec![vec![f as f64 + 2.0; BINS]; 9];
        lines.extend(
            encode_frame(65, &[1.0; BINS], &zones, &obj)
                .lines()
                .map(str::to_string),
        );
    }
    lines
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A 10 MB line in a TMF882x log is kept cut and fails its frame, naming its line and length,
/// so the bundle tprf writes stays readable; a bundle edited to hold 10 MB strings (a field, a
/// parameter's name, a raw source line) or a checksum that is not one is refused, naming the
/// file and the field, and the error does not carry the 10 MB on.
#[test]
fn absurd_string_sizes_in_a_histogram_capture_are_refused_by_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ten_mb = "7".repeat(10 << 20);
    let mut lines = ams_log(3);
    // Frame 2's sub-packet 4: a field of 10 MB.
    lines[31 + 4] = format!("#Raw,65,4,{ten_mb}");
    std::fs::write(d.join("log.txt"), lines.join("\n") + "\n").unwrap();
    let ran = run(d, &["import", "ams-text", "log.txt", "-o", "ams"]);
    ran.assert_code(0);
    assert!(ran.stdout.contains("imported 2 frames"), "{ran:?}");
    let m = manifest_of(&d.join("ams"));
    let problem = m["gaps"][0]["problem"].as_str().unwrap();
    assert!(
        problem.contains("line 36")
            && problem.contains(&format!("{} bytes long", ten_mb.len() + 10)),
        "{problem}"
    );
    let gap_bytes = std::fs::metadata(d.join("ams/gap-0001.raw.txt"))
        .unwrap()
        .len();
    assert!(gap_bytes < 64 << 10, "the gap kept {gap_bytes} bytes");
    run(d, &["replay", "ams"]).assert_code(0);

    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let long = ten_mb.clone();
    let cases: Vec<(&str, Edit, &[&str])> = vec![
        (
            "position",
            Box::new(move |m| m["frames"][0]["source_position"] = long.clone().into()),
            &[
                "capture.json",
                "frames[0].source_position is 10485760 bytes long",
            ],
        ),
        (
            "name",
            Box::new({
                let long = ten_mb.clone();
                move |m| m["frames"][1]["parameters"]["values"][long.as_str()] = 1.0.into()
            }),
            &[
                "capture.json",
                "a field name in frames[1].parameters.values",
            ],
        ),
        (
            "resource",
            Box::new({
                let long = ten_mb.clone();
                move |m| m["imported"]["source"] = long.clone().into()
            }),
            &["capture.json", "imported.source is 10485760 bytes long"],
        ),
        (
            "source-size",
            Box::new(|m| m["imported"]["source_bytes"] = (5u64 << 30).into()),
            &[
                "capture.json",
                "imported.source_bytes 5368709120 is more than",
            ],
        ),
        (
            "checksum",
            Box::new(|m| m["gaps"][0]["raw_sha256"] = "not-hex".into()),
            &["capture.json", "gaps[0].raw_sha256", "not a SHA-256"],
        ),
    ];
    for (name, edit, words) in cases {
        let bundle = copy_bundle(&d.join("ams"), &d.join(name));
        edit_manifest(&bundle, edit);
        let ran = run(d, &["replay", name]);
        ran.assert_code(3).assert_stderr_has(words);
        assert!(
            ran.stderr.len() < 4096,
            "{name}: {} bytes of stderr",
            ran.stderr.len()
        );
    }
    // A raw source file holding one 10 MB line, its checksum updated to match.
    let bundle = copy_bundle(&d.join("ams"), &d.join("raw-line"));
    let raw = format!("#Raw,65,0,{ten_mb}\n");
    std::fs::write(bundle.join("histogram-0001.raw.txt"), &raw).unwrap();
    edit_manifest(&bundle, |m| {
        m["frames"][0]["raw_sha256"] = sha256_hex(raw.as_bytes()).into()
    });
    let ran = run(d, &["replay", "raw-line"]);
    ran.assert_code(3)
        .assert_stderr_has(&["histogram-0001.raw.txt", "line 1 is 10485770 bytes long"]);
    assert!(
        ran.stderr.len() < 4096,
        "{} bytes of stderr",
        ran.stderr.len()
    );
}

/// A stream log whose capture.json vouches for more than the memory limit (a sparse file of
/// 2.5 GiB, past the 2 GiB `ulimit -v`) is hashed a chunk at a time and refused for its checksum
/// (it was read whole before: the allocation failed and the process aborted); one longer than
/// what capture.json vouches for plus one raw text's limit, or shorter, is refused unread.
#[test]
fn a_stream_log_is_checked_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("log.txt"), ams_log(2).join("\n") + "\n").unwrap();
    run(d, &["import", "ams-text", "log.txt", "-o", "ams"]).assert_code(0);
    let vouched: u64 = 5 << 29;
    for (name, size, words) in [
        (
            "huge",
            vouched,
            &["stream.raw.txt", "SHA-256 of the first"][..],
        ),
        (
            "longer",
            vouched + (65 << 20),
            &["stream.raw.txt", "vouches for"][..],
        ),
        (
            "shorter",
            vouched - 1,
            &["stream.raw.txt", "vouches for"][..],
        ),
    ] {
        let bundle = copy_bundle(&d.join("ams"), &d.join(name));
        std::fs::File::create(bundle.join("stream.raw.txt"))
            .unwrap()
            .set_len(size)
            .unwrap();
        edit_manifest(&bundle, |m| {
            m["stream_log"] = serde_json::json!({
                "file": "stream.raw.txt", "bytes": vouched, "sha256": "0".repeat(64),
            })
        });
        run(d, &["replay", name])
            .assert_code(3)
            .assert_stderr_has(words);
    }
}

// ---- 4. Capture interruption reasons -----------------------------------------------------------

fn manifest_of(bundle: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(bundle.join("capture.json")).unwrap()).unwrap()
}

#[test]
fn sigterm_during_a_capture_records_why_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let cap = dir.path().join("cap");
    let mut child = Command::new(TPRF)
        .args(["capture", "--device", "mock::rigol", "--points", "2000"])
        .args(["--shots", "1000000", "-o", "cap"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !cap.join("waveform-0002.csv").exists() {
        if started.elapsed() > DEADLINE {
            let _ = child.kill();
            panic!("no shot recorded");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let sent = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let deadline = Instant::now() + DEADLINE;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("still running after SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    assert_eq!(status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("SIGTERM"), "{stderr}");
    let manifest = manifest_of(&cap);
    assert_eq!(manifest["complete"], false);
    let why = manifest["interruption"].as_str().unwrap();
    assert!(why.starts_with("interrupted by SIGTERM after "), "{why}");
    assert!(
        !names_in(&cap)
            .iter()
            .any(|n| tprf::files::is_temporary_name(n)),
        "{:?}",
        names_in(&cap)
    );
}

#[test]
fn a_capture_that_cannot_write_a_shot_records_why() {
    let dir = tempfile::tempdir().unwrap();
    // 2000 points at 1 us/div: a CSV of about 50 kB; 8 KiB per file holds the manifest only,
    // as a disk that fills during the first shot.
    let args: Vec<&OsStr> = [
        "capture",
        "--device",
        "mock::rigol",
        "--seconds-per-div",
        "1e-6",
        "--points",
        "2000",
        "--shots",
        "3",
        "-o",
        "cap",
    ]
    .iter()
    .map(OsStr::new)
    .collect();
    let ran = run_in(
        dir.path(),
        &args,
        &Limits {
            file_blocks: Some(16),
        },
    );
    ran.assert_code(1)
        .assert_stderr_has(&["waveform-0001.csv", "0 earlier shots kept"]);
    let cap = dir.path().join("cap");
    assert_eq!(names_in(&cap), ["capture.json"]);
    let manifest = manifest_of(&cap);
    assert_eq!(manifest["complete"], false);
    assert_eq!(manifest["shots"], serde_json::json!([]));
    let why = manifest["interruption"].as_str().unwrap();
    assert!(why.starts_with("writing shot 1 failed: "), "{why}");
    assert!(why.contains("waveform-0001.csv"), "{why}");
}

#[test]
fn the_capture_folder_is_checked_before_the_instrument_is_opened() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Nothing listens on this port: opening it would be a device fault (4), not what is wrong.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let device = format!("TCPIP0::127.0.0.1::{port}::SOCKET");
    std::fs::create_dir(d.join("taken")).unwrap();
    std::fs::write(d.join("taken/capture.json"), "{}").unwrap();
    std::fs::write(d.join("a-file"), "x").unwrap();
    run(d, &["capture", "--device", &device, "-o", "taken"])
        .assert_code(1)
        .assert_stderr_has(&["taken", "already holds a capture"]);
    run(d, &["capture", "--device", &device, "-o", "a-file/cap"])
        .assert_code(1)
        .assert_stderr_has(&["a-file", "is not a folder"]);
    assert_eq!(names_in(d), ["a-file", "taken"]);
}

// ---- 5. The mock scope cannot be locked --------------------------------------------------------

/// `tprf mock-scope` on a free loopback port; ended when dropped.
struct MockScopeProcess {
    child: std::process::Child,
    port: u16,
    _dir: tempfile::TempDir,
}

impl MockScopeProcess {
    fn start() -> MockScopeProcess {
        let dir = tempfile::tempdir().unwrap();
        let mut child = Command::new(TPRF)
            .args([
                "mock-scope",
                "--listen",
                "127.0.0.1:0",
                "--port-file",
                "port",
            ])
            .current_dir(dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let port_file = dir.path().join("port");
        let started = Instant::now();
        while !port_file.exists() {
            if started.elapsed() > DEADLINE {
                let _ = child.kill();
                panic!("the mock scope did not start");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let port = std::fs::read_to_string(&port_file)
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        MockScopeProcess {
            child,
            port,
            _dir: dir,
        }
    }

    fn connect(&self) -> std::net::TcpStream {
        std::net::TcpStream::connect(("127.0.0.1", self.port)).unwrap()
    }
}

impl Drop for MockScopeProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Ask `*IDN?` and read the reply line, within `within`.
fn identify(stream: &mut std::net::TcpStream, within: Duration) -> std::io::Result<String> {
    use std::io::Write;
    stream.set_read_timeout(Some(within))?;
    stream.write_all(b"*IDN?\n")?;
    let mut reply = Vec::new();
    let mut byte = [0u8; 1];
    while !reply.ends_with(b"\n") {
        if stream.read(&mut byte)? == 0 {
            return Err(std::io::ErrorKind::UnexpectedEof.into());
        }
        reply.push(byte[0]);
    }
    Ok(String::from_utf8_lossy(&reply).into_owned())
}

#[test]
fn idle_slowloris_and_non_reading_clients_cannot_lock_the_mock_scope() {
    use std::io::Write;
    let scope = MockScopeProcess::start();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let mut hostile = Vec::new();
    // Every one of the 8 slots: 3 silent clients, 3 that send a command a byte at a time and
    // never end it, 2 that ask for replies and never read them.
    for _ in 0..3 {
        hostile.push(scope.connect());
    }
    let mut slow = Vec::new();
    for _ in 0..3 {
        let mut s = scope.connect();
        let stop = stop.clone();
        slow.push(std::thread::spawn(move || {
            while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                if s.write_all(b"A").is_err() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(200));
            }
        }));
    }
    for _ in 0..2 {
        let mut s = scope.connect();
        s.set_write_timeout(Some(Duration::from_secs(2))).unwrap();
        // About 4 MB of replies queued, more than the socket buffers hold.
        let _ = s.write_all(&b"*IDN?\n".repeat(80_000));
        hostile.push(s);
    }
    std::thread::sleep(Duration::from_millis(1500));
    // Well-behaved clients, one after another, each served within a few seconds.
    for attempt in 0..3 {
        let started = Instant::now();
        let mut good = scope.connect();
        let reply = identify(&mut good, Duration::from_secs(5))
            .unwrap_or_else(|e| panic!("client {attempt} not served: {e}"));
        assert!(reply.contains("MOCK-TPRF-"), "{reply}");
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "{:?}",
            started.elapsed()
        );
    }
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    for t in slow {
        t.join().unwrap();
    }
}

#[test]
fn a_command_line_left_unfinished_is_closed_after_its_deadline() {
    use std::io::Write;
    let scope = MockScopeProcess::start();
    let mut s = scope.connect();
    s.write_all(b"*ID").unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let started = Instant::now();
    let mut buf = [0u8; 16];
    // The server closes the connection: a read returns 0 (or a reset), well before 20 s.
    let ended = matches!(s.read(&mut buf), Ok(0) | Err(_));
    assert!(ended);
    let waited = started.elapsed();
    assert!(
        waited >= Duration::from_secs(4) && waited < Duration::from_secs(10),
        "{waited:?}"
    );
}

// ---- 6. Meshes and scenes ---------------------------------------------------------------------

#[test]
fn a_truncated_obj_face_is_an_error_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("cut.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 0 2 0\nf 1 2 3\nf 2 3\n",
    )
    .unwrap();
    mesh_scene(d, "scene.json", "cut.obj");
    run(d, &["check", "scene.json"])
        .assert_code(1)
        .assert_stderr_has(&["cut.obj", "line 6", "2 vertices"]);
}

#[test]
fn nan_and_infinite_vertices_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, value, word) in [("nan.obj", "nan", "NaN"), ("inf.obj", "inf", "infinite")] {
        std::fs::write(
            d.join(name),
            format!("v -1 -1 0\nv 1 {value} 0\nv 0 1 0\nf 1 2 3\n"),
        )
        .unwrap();
        mesh_scene(d, "scene.json", name);
        run(d, &["check", "scene.json"])
            .assert_code(1)
            .assert_stderr_has(&[name, "line 2", "vertex 2", word]);
    }
}

#[test]
fn check_says_where_a_mesh_outside_the_scene_folder_resolved() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir_all(d.join("scenes")).unwrap();
    std::fs::create_dir_all(d.join("shared")).unwrap();
    std::fs::write(d.join("shared/tri.obj"), TRIANGLE_OBJ).unwrap();
    mesh_scene(&d.join("scenes"), "scene.json", "../shared/tri.obj");
    let ran = run(d, &["check", "scenes/scene.json"]);
    ran.assert_code(0);
    let resolved = std::fs::canonicalize(d.join("shared/tri.obj")).unwrap();
    let all = format!("{}{}", ran.stdout, ran.stderr);
    assert!(
        all.contains("outside the scene's folder") && all.contains(&resolved.display().to_string()),
        "{all}"
    );
    // Inside the folder, nothing is said.
    std::fs::write(d.join("scenes/tri.obj"), TRIANGLE_OBJ).unwrap();
    mesh_scene(&d.join("scenes"), "inside.json", "tri.obj");
    let ran = run(d, &["check", "scenes/inside.json"]);
    ran.assert_code(0);
    assert!(!format!("{}{}", ran.stdout, ran.stderr).contains("outside the scene's folder"));
}
