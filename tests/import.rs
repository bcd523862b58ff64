//! `tprf import` end to end: each importer's bundle read back (`read_capture`) gives the source's
//! numbers, and `tprf replay` verifies it. The expected numbers come from the sources themselves,
//! read here independently of the importers (serde_json values, a text-stream encoder written
//! for this test, the values the sigrok fixture's script recorded, numbers typed in).

use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use tprf::capture::{BinWidth, CaptureData, Manifest, read_capture};
use tprf::import::ams_text;

fn tprf() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tprf"))
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn import(kind: &str, source: &Path, bundle: &Path, extra: &[&str]) -> String {
    let out = tprf()
        .args(["import", kind])
        .arg(source)
        .arg("-o")
        .arg(bundle)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn replay_ok(bundle: &Path) -> String {
    let out = tprf().arg("replay").arg(bundle).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn sweep() -> Vec<Value> {
    let text = std::fs::read_to_string(repo("captures/tmf8820-plane-distance/distance_data.json"))
        .unwrap();
    serde_json::from_str::<Vec<Value>>(&text).unwrap()
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn the_tmf8820_sweep_imports_with_every_number_of_its_records() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("sweep");
    let source = repo("captures/tmf8820-plane-distance/distance_data.json");
    let said = import("tmf8820-json", &source, &bundle, &["--bin-width-ps", "92"]);
    assert!(
        said.contains("imported 159 frames of 9 zones x 128 bins (bin width 92.000 ps)"),
        "{said}"
    );
    let capture = read_capture(&bundle).unwrap();
    let CaptureData::Histogram(h) = &capture.data else {
        panic!("a histogram capture")
    };
    assert_eq!(h.sensor_model, "tmf8820");
    assert_eq!(h.zone_grid, Some([3, 3]));
    assert_eq!(h.bin_width, BinWidth::Reported { seconds: 92e-12 });
    let records = sweep();
    assert_eq!(h.frames.len(), records.len());
    for (frame, record) in h.frames.iter().zip(&records) {
        for (z, zone) in record["hists"].as_array().unwrap().iter().enumerate() {
            assert_eq!(
                frame.zones[z],
                numbers(zone),
                "frame {} zone {z}",
                frame.index
            );
        }
        assert_eq!(
            frame.reference.as_ref().unwrap(),
            &numbers(&record["reference_hist"])
        );
        let pose = frame.parameters.pose.unwrap();
        for (r, row) in record["pose"].as_array().unwrap().iter().enumerate() {
            assert_eq!(pose[r].to_vec(), numbers(row));
        }
        assert_eq!(
            frame.parameters.values["distance_m"],
            record["dist_to_plane"].as_f64().unwrap()
        );
        let chip = &record["distances"][0];
        assert_eq!(frame.temperature_c, chip["temperature"].as_f64());
        let depths = numbers(&chip["depths_1"]);
        let confs = numbers(&chip["confs_2"]);
        for r in &frame.on_chip {
            let z = r.zone as usize - 1;
            if r.target == 1 {
                assert_eq!(r.distance_m, depths[z] / 1000.0);
            } else {
                assert_eq!(r.confidence, confs[z]);
            }
        }
        assert_eq!(frame.on_chip.len(), 18);
    }
    let summary = replay_ok(&bundle);
    assert!(
        summary.contains("frames     159, every checksum verified"),
        "{summary}"
    );
    // The source's copy is verified too: a changed byte fails replay (exit 3).
    let copy = bundle.join("source.json");
    let mut bytes = std::fs::read(&copy).unwrap();
    bytes[100] ^= 0x20;
    std::fs::write(&copy, bytes).unwrap();
    let out = tprf().arg("replay").arg(&bundle).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("source.json: SHA-256"));
}

/// The ams driver's text stream of one record, written here from the line format in
/// docs/instruments.md (not with the importer's code).
fn ams_frame(record: &Value, measurement: u64) -> Vec<String> {
    let mut channels = vec![numbers(&record["reference_hist"])];
    channels.extend(record["hists"].as_array().unwrap().iter().map(numbers));
    let mut lines = Vec::new();
    for sub in 0..30 {
        let (channel, byte) = (sub % 10, sub / 10);
        let mut line = format!("#Raw,65,{sub}");
        for &c in &channels[channel] {
            let _ = write!(line, ",{}", (c as u64 >> (8 * byte)) & 0xff);
        }
        lines.push(line);
    }
    let chip = &record["distances"][0];
    let mut obj = vec![0u64; 78];
    obj[1] = 65;
    obj[2] = measurement;
    obj[3] = chip["temperature"].as_u64().unwrap();
    obj[4] = chip["num_valid_results"].as_u64().unwrap();
    obj[5] = chip["tick"].as_u64().unwrap();
    for z in 0..9 {
        obj[6 + 2 * z] = chip["depths_1"][z].as_u64().unwrap();
        obj[7 + 2 * z] = chip["confs_1"][z].as_u64().unwrap();
        obj[42 + 2 * z] = chip["depths_2"][z].as_u64().unwrap();
        obj[43 + 2 * z] = chip["confs_2"][z].as_u64().unwrap();
    }
    let fields: Vec<String> = obj[1..].iter().map(u64::to_string).collect();
    lines.push(format!("#Obj,{}", fields.join(",")));
    lines
}

#[test]
fn the_sweep_as_an_ams_text_log_reads_back_bit_identical() {
    let records = sweep();
    let mut log = String::from("TMF882x Arduino driver, 3x3 mode\r\n");
    for (i, r) in records.iter().enumerate() {
        for line in ams_frame(r, i as u64) {
            log.push_str(&line);
            log.push_str("\r\n");
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let source = dir.path().join("log.txt");
    std::fs::write(&source, &log).unwrap();
    let bundle = dir.path().join("ams");
    let said = import("ams-text", &source, &bundle, &[]);
    assert!(
        said.contains("imported 159 frames") && said.contains("0 gaps"),
        "{said}"
    );
    assert!(said.contains("1 other lines skipped"), "{said}");
    let capture = read_capture(&bundle).unwrap();
    let h = capture.histogram().unwrap();
    assert_eq!(h.bin_width, BinWidth::Uncalibrated);
    for (frame, record) in h.frames.iter().zip(&records) {
        for (z, zone) in record["hists"].as_array().unwrap().iter().enumerate() {
            assert_eq!(frame.zones[z], numbers(zone));
        }
        assert_eq!(
            frame.reference.as_ref().unwrap(),
            &numbers(&record["reference_hist"])
        );
        assert_eq!(
            frame.temperature_c,
            record["distances"][0]["temperature"].as_f64()
        );
    }
    // Each frame keeps its 31 lines as they came.
    let Manifest::Histogram(m) = &capture.manifest else {
        panic!()
    };
    let raw = std::fs::read_to_string(bundle.join(m.frames[3].raw.as_ref().unwrap())).unwrap();
    assert_eq!(raw.lines().count(), 31);
    assert_eq!(raw.lines().next().unwrap(), ams_frame(&records[3], 3)[0]);
    replay_ok(&bundle);
}

#[test]
fn a_damaged_stream_gives_the_documented_frames_and_gaps() {
    let records = sweep();
    let frame = |i: usize| ams_frame(&records[i], i as u64);
    let mut lines: Vec<String> = Vec::new();
    lines.extend(frame(0)[12..].iter().cloned()); // started mid-frame: 18 #Raw + #Obj
    lines.extend(frame(1)); // good
    let mut dropped = frame(2);
    dropped.remove(7); // sub-packet 7 lost
    lines.extend(dropped);
    lines.push("garbage from the driver".to_string()); // between frames: skipped
    let mut repeated = frame(3);
    repeated[5] = repeated[4].clone(); // sub-packet 4 twice, 5 never
    lines.extend(repeated);
    lines.extend(frame(4)); // good
    let mut malformed = frame(5);
    let mut fields: Vec<String> = malformed[9].split(',').map(str::to_string).collect();
    fields[3] = "x12".to_string(); // d0
    malformed[9] = fields.join(",");
    lines.extend(malformed);
    lines.extend(frame(6)[..30].iter().cloned()); // no #Obj
    lines.extend(frame(7)); // good
    lines.extend(frame(8)[..10].iter().cloned()); // cut off
    let text = lines.join("\n") + "\n";
    let log = ams_text::parse(text.as_bytes());
    let frames: Vec<_> = log.frames().collect();
    assert_eq!(frames.len(), 3);
    let numbers_of = |i: usize| numbers(&records[i]["hists"][4]);
    assert_eq!(frames[0].frame.zones[4], numbers_of(1));
    assert_eq!(frames[1].frame.zones[4], numbers_of(4));
    assert_eq!(frames[2].frame.zones[4], numbers_of(7));
    let problems: Vec<&str> = log.gaps().map(|g| g.problem.as_str()).collect();
    assert_eq!(problems.len(), 6, "{problems:?}");
    assert_eq!(problems[0], "the log starts mid-frame");
    assert_eq!(problems[1], "sub-packet 7 is missing");
    assert!(
        problems[2].ends_with("sub-packet 4 repeated"),
        "{}",
        problems[2]
    );
    assert!(problems[3].contains("field 3 (d0) \"x"), "{}", problems[3]);
    assert_eq!(problems[4], "no #Obj line closes the frame");
    assert_eq!(problems[5], "the log ends mid-frame");
    assert_eq!(log.skipped_lines, 1);
    // Gaps keep their lines: the dropped frame's 30 lines are all in its gap, none in a frame.
    let gap = log.gaps().nth(1).unwrap();
    assert_eq!(gap.raw.lines().count(), 30);
    assert_eq!((gap.first_line, gap.last_line), (51, 80));
    // Through the binary, the bundle records the gaps in order, after the right frames.
    let dir = tempfile::tempdir().unwrap();
    let source = dir.path().join("damaged.txt");
    std::fs::write(&source, &text).unwrap();
    let bundle = dir.path().join("b");
    let said = import("ams-text", &source, &bundle, &[]);
    assert!(
        said.contains("imported 3 frames") && said.contains("6 gaps"),
        "{said}"
    );
    let capture = read_capture(&bundle).unwrap();
    let m = capture.manifest.as_histogram().unwrap();
    let after: Vec<u32> = m.gaps.iter().map(|g| g.after_frame).collect();
    assert_eq!(after, vec![0, 1, 1, 2, 2, 3]);
    assert!(replay_ok(&bundle).contains("gaps       6"));
}

#[test]
fn a_sigrok_session_imports_its_float32_samples_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("sr");
    import(
        "sigrok-sr",
        &repo("tests/fixtures/sigrok/two-channels.sr"),
        &bundle,
        &[],
    );
    let expected: Value = serde_json::from_str(
        &std::fs::read_to_string(repo("tests/fixtures/sigrok/two-channels.expected.json")).unwrap(),
    )
    .unwrap();
    let capture = read_capture(&bundle).unwrap();
    let shots = capture.shots();
    assert_eq!(shots.len(), 2);
    for (shot, name) in shots.iter().zip(["CH1", "CH2"]) {
        assert_eq!(shot.record.channel_name.as_deref(), Some(name));
        let values: Vec<f32> = numbers(&expected["channels"][name])
            .iter()
            .map(|&v| v as f32)
            .collect();
        assert_eq!(shot.waveform.volts, values);
        assert_eq!(shot.waveform.dt_s, 1e-9);
    }
    let imported = capture.manifest.imported().unwrap();
    assert_eq!(
        imported.source_bytes,
        std::fs::metadata(repo("tests/fixtures/sigrok/two-channels.sr"))
            .unwrap()
            .len()
    );
    replay_ok(&bundle);
    // An imported capture has no dialect to serve as a replay:: scope, and says so.
    let out = tprf()
        .args(["capture", "--device"])
        .arg(format!("replay::{}", bundle.display()))
        .arg("-o")
        .arg(dir.path().join("again"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be served as a replay:: scope"));
}

#[test]
fn sigrok_csv_frames_become_shots_on_one_time_axis() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("csv");
    import(
        "sigrok-csv",
        &repo("tests/fixtures/sigrok/two-frames.csv"),
        &bundle,
        &[],
    );
    let capture = read_capture(&bundle).unwrap();
    let shots = capture.shots();
    assert_eq!(shots.len(), 4);
    let ch2_frame2: Vec<f32> = ["-0.2475", "-0.247", "-0.2465", "-0.246", "-0.2455"]
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(shots[3].waveform.volts, ch2_frame2);
    assert_eq!(shots[3].record.channel_name.as_deref(), Some("CH2"));
    assert_eq!(shots[3].waveform.units, "V");
    assert_eq!(shots[2].waveform.t0_s, 5e-9);
    assert_eq!(
        shots[0].waveform.volts[1],
        "0.00135".parse::<f32>().unwrap()
    );
    replay_ok(&bundle);
}

#[test]
fn a_plain_csv_round_trips_to_float32() {
    let dir = tempfile::tempdir().unwrap();
    let source = dir.path().join("trace.csv");
    let mut text = String::from("time_s,photodiode_v\n");
    let values: Vec<String> = (0..500)
        .map(|i| format!("{:.6e}", (i as f64 * 0.37).sin() * 1e-3))
        .collect();
    for (i, v) in values.iter().enumerate() {
        let _ = writeln!(text, "{:.4e},{v}", -2e-8 + i as f64 * 2e-10);
    }
    std::fs::write(&source, &text).unwrap();
    let bundle = dir.path().join("plain");
    import("csv", &source, &bundle, &["--units", "V"]);
    let capture = read_capture(&bundle).unwrap();
    let w = &capture.shots()[0].waveform;
    let expected: Vec<f32> = values.iter().map(|v| v.parse().unwrap()).collect();
    assert_eq!(w.volts, expected);
    assert!(
        (w.t0_s + 2e-8).abs() < 1e-20 && (w.dt_s - 2e-10).abs() < 1e-22,
        "{} {}",
        w.t0_s,
        w.dt_s
    );
    assert!(replay_ok(&bundle).contains("1 of 1 requested"));
}
