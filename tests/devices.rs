//! Drivers against the mock scopes, end to end without hardware: every dialect over the in-memory
//! transport (checked against the physics of the built-in plane scene), over a serial
//! pseudo-terminal pair, and under a catalogue of faults injected between driver and instrument.

use std::io::{self, Read, Write};
use std::path::Path;
use std::sync::{Arc, OnceLock};
use std::time::Duration;
use tprf::capture::{CaptureWriter, read_capture};
use tprf::device::scope::{Dialect, Oscilloscope, ScopeSettings, driver_for};
use tprf::device::transport::memory::MemoryTransport;
use tprf::mock::hardware::{SCOPE_NOISE, hardware};
use tprf::mock::{MockScope, MockSource};
use tprf::test_support::faults::{Fault, FaultyInstrument};

fn plane_source() -> Arc<MockSource> {
    static SOURCE: OnceLock<Arc<MockSource>> = OnceLock::new();
    SOURCE
        .get_or_init(|| Arc::new(MockSource::from_scene(None, 1).unwrap()))
        .clone()
}

/// `settings` at 100 us/div: a span of 1 ms or more, long enough for every dialect's top rate to
/// fill the memory depth (a fast time base gives only the screen's span at that rate).
fn deep_memory(mut settings: ScopeSettings) -> ScopeSettings {
    settings.timebase.seconds_per_div = 100e-6;
    settings
}

fn mock_driver(dialect: Dialect, points: usize) -> Box<dyn Oscilloscope> {
    let scope = MockScope::new(dialect, plane_source(), points);
    driver_for(
        dialect,
        MemoryTransport::new(scope, format!("mock::{dialect}")),
    )
}

#[test]
fn every_dialect_reads_a_pulse_whose_area_matches_the_closed_form() {
    // docs/ground-truths.md, the co-located plane: flat detector 1 m over the plane, 60 degree cone, albedo 0.5, 1 J:
    // (64/5) rho I h^3 ((2h)^-5 - (4h)^-5) J m^-2 per joule emitted. Through the default front
    // end, the scope-photodiode sensor, the pulse's area is that exposure times the charge per
    // unit (electrons per value x cycles x e) times the transimpedance.
    let intensity = 1.0 / (4.0 * std::f64::consts::PI);
    let exposure = 64.0 / 5.0 * 0.5 * intensity * (2f64.powi(-5) - 4f64.powi(-5));
    let sensor = tprf::sensor::load_sensor("scope-photodiode")
        .unwrap()
        .sensor;
    let tprf::sensor::Readout::Scope {
        transimpedance_ohm, ..
    } = sensor.readout
    else {
        panic!("scope-photodiode has a scope readout")
    };
    let area_v_s = exposure
        * sensor.electrons_per_value()
        * sensor.cycles
        * tprf::sensor::pipeline::ELEMENTARY_CHARGE_C
        * transimpedance_ohm;
    let averages = 256;
    for dialect in Dialect::ALL {
        let mut scope = mock_driver(dialect, 20_000);
        let id = scope.identify().unwrap();
        assert_eq!(Dialect::from_identity(&id), Some(dialect), "{id}");
        // Keep the mock's autoscale (the 1.3 mV pulse would be under one code at 50 mV/div).
        let mut settings = ScopeSettings::time_of_flight(1, averages);
        settings.vertical.volts_per_div = scope.read_volts_per_div(1).unwrap();
        scope.configure(&settings).unwrap();
        let w = scope.acquire(1, Duration::from_secs(1)).unwrap();
        // 5 ns/div: the screen's span at the instrument's top rate, not the 20 000 asked for.
        let h = hardware(dialect);
        let points = h.record_points(settings.timebase.seconds_per_div, 20_000);
        assert_eq!(w.len(), points, "{dialect}");
        assert_eq!(w.raw.len(), points);
        assert!(
            (w.dt_s * h.max_sample_rate_hz - 1.0).abs() < 0.01,
            "{dialect}: {}",
            w.dt_s
        );
        let area: f64 = w.volts.iter().map(|&v| f64::from(v)).sum::<f64>() * w.dt_s;
        // Tolerance: the render's Monte Carlo error (2%, as before the sensor front end) plus
        // four standard deviations of the summed samples, each off by the averaged noise and
        // by rounding to a code (a uniform error of one code's width, sd width / sqrt 12).
        let code_v = w.formula.volts(1.0) - w.formula.volts(0.0);
        let noise_v =
            SCOPE_NOISE.v_rms(settings.vertical.volts_per_div) / f64::from(averages).sqrt();
        let sample_sd = (noise_v.powi(2) + code_v.powi(2) / 12.0).sqrt();
        let area_sd = (points as f64).sqrt() * w.dt_s * sample_sd;
        let tolerance = 0.02 + 4.0 * area_sd / area_v_s;
        eprintln!(
            "{dialect}: {points} points at {:.3} GSa/s, {} V/div, area / closed form {:.4}, tolerance {tolerance:.4}",
            1e-9 / w.dt_s,
            settings.vertical.volts_per_div,
            area / area_v_s
        );
        assert!(
            (area / area_v_s - 1.0).abs() < tolerance,
            "{dialect}: pulse area {area:e} V s, closed form {area_v_s:e}, tolerance {tolerance}"
        );
        // The light arrives after 2 m of travel (6.67 ns); the preset's pulse is centred 2 ns
        // later, then its 0.5 ns tail and the two-pole 100 MHz filter (about 3.2 ns of group
        // delay) move the peak later still, never earlier.
        let peak = (0..w.len())
            .max_by(|&a, &b| w.volts[a].total_cmp(&w.volts[b]))
            .unwrap();
        let peak_s = w.time_s(peak);
        assert!(
            (8.0e-9..14e-9).contains(&peak_s),
            "{dialect}: peak at {peak_s:e} s"
        );
        // The autoscale kept the peak on screen and above a division.
        let peak_div = f64::from(w.volts[peak]) / settings.vertical.volts_per_div;
        assert!((1.0..=4.0).contains(&peak_div), "{dialect}: {peak_div} div");
        // Codes decode with the vendor's formula: the raw bytes and the volts agree.
        for (code, &v) in w.codes().zip(&w.volts).step_by(7) {
            assert_eq!(w.formula.volts(f64::from(code)) as f32, v);
        }
    }
}

#[test]
fn long_records_are_read_in_the_vendors_chunks() {
    // 600 000 points: Rigol needs three :WAV:DATA? reads of at most 250 000, and the mock,
    // like the scope, never sends more per read; the pulse sits in the second chunk.
    for dialect in [Dialect::Rigol, Dialect::Tektronix, Dialect::Siglent] {
        let mut scope = mock_driver(dialect, 600_000);
        let mut settings = ScopeSettings::time_of_flight(1, 1);
        // 100 us/div: a span of 1 ms or more, which at 1 GSa/s or faster fills a 600 000-point
        // memory; the trigger at the screen's centre, so the pulse sits near point 300 000.
        settings.timebase.seconds_per_div = 100e-6;
        settings.timebase.delay_s = 0.0;
        scope.configure(&settings).unwrap();
        let w = scope.acquire(1, Duration::from_secs(1)).unwrap();
        assert_eq!(w.len(), 600_000, "{dialect}");
        // The same shot read through a fresh driver in one go would equal it: check instead that
        // the time axis and the chunk joins are seamless (noise only past the pulse, no repeat).
        assert_ne!(w.raw[260_000..270_000], w.raw[510_000..520_000]);
        let late_mean: f64 = w.volts[300_000..]
            .iter()
            .map(|&v| f64::from(v))
            .sum::<f64>()
            / 300_000.0;
        assert!(late_mean.abs() < 1e-3, "{dialect}: {late_mean}");
    }
}

/// Serves a mock scope on the controlling side of a pseudo-terminal until the test ends.
#[cfg(unix)]
fn serve_on_pty(
    mut instrument: serialport::TTYPort,
    mut scope: MockScope,
    stop: Arc<std::sync::atomic::AtomicBool>,
) {
    use serialport::SerialPort;
    use std::sync::atomic::Ordering;
    let _ = instrument.set_timeout(Duration::from_millis(20));
    let mut buf = vec![0u8; 4096];
    let mut out = vec![0u8; 65536];
    while !stop.load(Ordering::Relaxed) {
        match instrument.read(&mut buf) {
            Ok(0) => return,
            Ok(n) => {
                let _ = scope.write_all(&buf[..n]);
                while scope.pending_reply_bytes() > 0 {
                    let Ok(m) = scope.read(&mut out) else { break };
                    if instrument.write_all(&out[..m]).is_err() {
                        return;
                    }
                }
            }
            Err(e) if e.kind() == io::ErrorKind::TimedOut => continue,
            Err(_) => return,
        }
    }
}

#[cfg(unix)]
#[test]
fn a_capture_through_a_serial_pseudo_terminal_replays_bit_exact() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use tprf::open::{ConnectOptions, connect};
    let (instrument, terminal) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    let path = serialport::SerialPort::name(&terminal).expect("the terminal's path");
    let stop = Arc::new(AtomicBool::new(false));
    let scope = MockScope::new(Dialect::Keysight, plane_source(), 5_000);
    let server = {
        let stop = stop.clone();
        std::thread::spawn(move || serve_on_pty(instrument, scope, stop))
    };
    let resource = format!("ASRL{path}::INSTR");
    let mut connection = connect(&resource, &ConnectOptions::default()).unwrap();
    drop(terminal);
    assert_eq!(connection.scope.dialect(), Dialect::Keysight);
    let dir = tempfile::tempdir().unwrap();
    let bundle = dir.path().join("serial");
    let settings = ScopeSettings::time_of_flight(1, 4);
    connection.scope.configure(&settings).unwrap();
    let mut writer = CaptureWriter::create(
        &bundle,
        &connection.resource,
        connection.identity.clone(),
        Dialect::Keysight,
        settings,
        2,
        None,
    )
    .unwrap();
    let mut taken = Vec::new();
    for _ in 0..2 {
        let w = connection.scope.acquire(1, Duration::from_secs(2)).unwrap();
        writer.add_shot(&w).unwrap();
        taken.push(w);
    }
    writer.finish().unwrap();
    stop.store(true, Ordering::Relaxed);
    server.join().unwrap();
    let capture = read_capture(&bundle).unwrap();
    assert!(capture.manifest.complete());
    for (shot, w) in capture.shots().iter().zip(&taken) {
        assert_eq!(shot.waveform.raw, w.raw);
        assert_eq!(shot.waveform.volts, w.volts);
    }
}

// ---------------------------------------------------------------------------------------------
// The fault catalogue (tprf's one, in `test_support::faults`), each fault at one command,
// between driver and mock.

/// The clean reference: every reply trickles out three bytes per read, which is no fault.
fn trickle() -> Fault {
    Fault::Slow {
        delay: Duration::ZERO,
        max_bytes: 3,
    }
}

/// The host side of an in-memory link to `scope` misbehaving as `fault` says, and the flag
/// that turns true once the fault changed what the driver saw.
fn faulty_link(
    scope: MockScope,
    fault: Fault,
) -> (
    MemoryTransport<FaultyInstrument<MockScope>>,
    Arc<std::sync::atomic::AtomicBool>,
) {
    let faulty = FaultyInstrument::with_name(scope, "mock::faulty", [fault]);
    let fired = faulty.fired();
    (MemoryTransport::new(faulty, "mock::faulty"), fired)
}

const FAULT_SHOTS: u32 = 2;
const FAULT_POINTS: usize = 1_000;

/// Capture three shots through `fault`; returns the error (if any) and the bundle's shots' raw
/// bytes as read back and verified.
fn capture_through(
    dialect: Dialect,
    fault: Fault,
    dir: &Path,
) -> (Option<String>, Vec<Vec<u8>>, bool) {
    let scope = MockScope::new(dialect, plane_source(), FAULT_POINTS);
    let (link, fired) = faulty_link(scope, fault.clone());
    let mut driver = driver_for(dialect, link);
    let settings = ScopeSettings::time_of_flight(1, 2);
    let mut run = || -> Result<(), String> {
        let id = driver.identify().map_err(|e| e.to_string())?;
        driver.configure(&settings).map_err(|e| e.to_string())?;
        let mut writer = CaptureWriter::create(
            dir,
            "mock::faulty",
            id,
            dialect,
            settings,
            FAULT_SHOTS,
            None,
        )
        .unwrap();
        for _ in 0..FAULT_SHOTS {
            match driver.acquire(1, Duration::from_millis(50)) {
                Ok(w) => writer.add_shot(&w).unwrap(),
                Err(e) => {
                    writer.abandon(&e.to_string()).unwrap();
                    return Err(e.to_string());
                }
            }
        }
        writer.finish().unwrap();
        Ok(())
    };
    let error = run().err();
    let shots = if dir.join("capture.json").exists() {
        let capture = read_capture(dir).unwrap_or_else(|e| panic!("{fault:?}: {e}"));
        assert_eq!(capture.manifest.complete(), error.is_none(), "{fault:?}");
        capture
            .shots()
            .iter()
            .map(|s| s.waveform.raw.clone())
            .collect()
    } else {
        Vec::new()
    };
    (
        error,
        shots,
        fired.load(std::sync::atomic::Ordering::Relaxed),
    )
}

/// Run the whole catalogue on one dialect: every fault at every command of a clean capture.
fn fault_catalogue(dialect: Dialect) {
    // Memory-backed where there is one: thousands of fsyncs cost seconds on a disk.
    let shm = Path::new("/dev/shm");
    let root = if shm.is_dir() {
        tempfile::tempdir_in(shm).unwrap()
    } else {
        tempfile::tempdir().unwrap()
    };
    let mut runs = 0;
    let mut errors = 0;
    {
        let (error, reference, _) = capture_through(
            dialect,
            trickle(),
            &root.path().join(format!("{dialect}-slow")),
        );
        assert_eq!(error, None, "{dialect}: a slow instrument is not a fault");
        assert_eq!(reference.len(), FAULT_SHOTS as usize);
        // Every phase: each command of a clean run, from *IDN? to the last data read.
        let total = commands_of_clean_run(dialect);
        for n in 1..=total {
            for fault in [
                Fault::HangUpAtCommand(n),
                Fault::SilentFromCommand(n),
                Fault::GarbledReply(n),
                Fault::RepeatedReply(n),
                Fault::HalvedReply(n),
                Fault::MisstatedBlockLength {
                    command: n,
                    delta: 7,
                },
                Fault::MisstatedBlockLength {
                    command: n,
                    delta: -7,
                },
            ] {
                runs += 1;
                let dir = root.path().join(format!("{dialect}-{runs}"));
                let (error, kept, fired) = capture_through(dialect, fault.clone(), &dir);
                // Every shot in the bundle is bit-identical to the same shot of the clean run.
                for (i, raw) in kept.iter().enumerate() {
                    assert_eq!(
                        raw,
                        &reference[i],
                        "{dialect} {fault:?}: shot {} changed",
                        i + 1
                    );
                }
                match error {
                    Some(message) => {
                        errors += 1;
                        assert!(
                            message.contains("mock::faulty") && message.len() > 30,
                            "{dialect} {fault:?}: unclear error {message:?}"
                        )
                    }
                    // A fault the protocol absorbs (a repeated status reply, an unanswered
                    // command with no reply) must still give every shot, unchanged.
                    None => {
                        assert_eq!(kept.len(), FAULT_SHOTS as usize, "{dialect} {fault:?}");
                        // Only a repeated reply can be absorbed; anything else that changed what
                        // the driver saw must be noticed.
                        assert!(
                            !fired || matches!(fault, Fault::RepeatedReply(_)),
                            "{dialect} {fault:?} went unnoticed"
                        );
                    }
                }
            }
        }
    }
    assert!(runs > 100, "{dialect}: only {runs} fault runs");
    eprintln!("{dialect}: {runs} fault runs, {errors} errors");
}

#[test]
fn rigol_faults_give_clear_errors_and_keep_every_shot_taken() {
    fault_catalogue(Dialect::Rigol);
}

#[test]
fn siglent_faults_give_clear_errors_and_keep_every_shot_taken() {
    fault_catalogue(Dialect::Siglent);
}

#[test]
fn keysight_faults_give_clear_errors_and_keep_every_shot_taken() {
    fault_catalogue(Dialect::Keysight);
}

#[test]
fn tektronix_faults_give_clear_errors_and_keep_every_shot_taken() {
    fault_catalogue(Dialect::Tektronix);
}

/// Commands a clean capture sends, counted by a pass-through wrapper.
fn commands_of_clean_run(dialect: Dialect) -> usize {
    struct Counting {
        inner: MockScope,
        newlines: Arc<std::sync::atomic::AtomicUsize>,
    }
    impl Write for Counting {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            let n = buf.iter().filter(|&&b| b == b'\n').count();
            self.newlines
                .fetch_add(n, std::sync::atomic::Ordering::Relaxed);
            self.inner.write(buf)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }
    impl Read for Counting {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            self.inner.read(buf)
        }
    }
    let newlines = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let inner = MockScope::new(dialect, plane_source(), FAULT_POINTS);
    let link = MemoryTransport::new(
        Counting {
            inner,
            newlines: newlines.clone(),
        },
        "count",
    );
    let mut driver = driver_for(dialect, link);
    driver.identify().unwrap();
    driver
        .configure(&ScopeSettings::time_of_flight(1, 2))
        .unwrap();
    for _ in 0..FAULT_SHOTS {
        driver.acquire(1, Duration::from_millis(50)).unwrap();
    }
    newlines.load(std::sync::atomic::Ordering::Relaxed)
}

#[test]
fn a_capture_through_the_usbtmc_framed_mock_replays_bit_exact() {
    use tprf::device::transport::usbtmc::UsbtmcTransport;
    use tprf::open::ReplayScope;
    use tprf::test_support::emulated_usbtmc::{EmulatedConfig, EmulatedUsbtmc};
    // Plain framing, then Rigol's quirks: the header in a packet of its own, no short packet.
    for (split_header, no_short_packet) in [(false, false), (true, true)] {
        let config = EmulatedConfig {
            max_packet_size: 64,
            split_header,
            no_short_packet,
            ..EmulatedConfig::default()
        };
        let scope = MockScope::new(Dialect::Rigol, plane_source(), 300_000);
        let usb = UsbtmcTransport::open(
            EmulatedUsbtmc::new(scope, config),
            "USB0::0x1AB1::0x04CE::MOCK-TPRF-0001::INSTR",
            Duration::from_secs(2),
        )
        .unwrap();
        let mut driver = driver_for(Dialect::Rigol, usb);
        let id = driver.identify().unwrap();
        assert_eq!(id.model, "DS1054Z");
        let settings = deep_memory(ScopeSettings::time_of_flight(1, 1));
        driver.configure(&settings).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let bundle = dir.path().join("usb");
        let mut writer =
            CaptureWriter::create(&bundle, "USB0::...", id, Dialect::Rigol, settings, 2, None)
                .unwrap();
        let mut taken = Vec::new();
        for _ in 0..2 {
            // 300 000 points: two :WAV:DATA? chunks, each many 64-byte packets.
            let w = driver.acquire(1, Duration::from_secs(2)).unwrap();
            assert_eq!(w.len(), 300_000);
            writer.add_shot(&w).unwrap();
            taken.push(w);
        }
        writer.finish().unwrap();
        let mut replay = ReplayScope::open(&bundle).unwrap();
        for w in &taken {
            let again = replay.acquire(1, Duration::from_secs(1)).unwrap();
            assert_eq!(again.raw, w.raw);
            assert_eq!(again.volts, w.volts);
            assert_eq!((again.t0_s, again.dt_s), (w.t0_s, w.dt_s));
        }
        assert!(replay.acquire(1, Duration::from_secs(1)).is_err());
    }
}

#[test]
fn a_repeated_chunk_of_a_long_record_never_shifts_the_data_silently() {
    // 260 000 points: two Rigol chunks of different lengths; 500 000: two of the same length,
    // where only the driver's check of identical neighbours (then `*OPC?`) can see a shift. A
    // repeated reply anywhere must give an error or the very same bytes, never a chunk twice.
    for points in [260_000, 500_000] {
        let read = |fault: Fault| {
            let scope = MockScope::new(Dialect::Rigol, plane_source(), points);
            let (link, _) = faulty_link(scope, fault);
            let mut driver = driver_for(Dialect::Rigol, link);
            driver.identify().map_err(|e| e.to_string())?;
            driver
                .configure(&deep_memory(ScopeSettings::time_of_flight(1, 1)))
                .map_err(|e| e.to_string())?;
            driver
                .acquire(1, Duration::from_millis(50))
                .map(|w| w.raw)
                .map_err(|e| e.to_string())
        };
        let reference = read(trickle()).unwrap();
        let mut errors = 0;
        for n in 1..40 {
            match read(Fault::RepeatedReply(n)) {
                Ok(raw) => assert!(raw == reference, "{points}: Repeat({n}) changed the data"),
                Err(message) => {
                    errors += 1;
                    assert!(message.contains("mock::faulty"), "{message}");
                }
            }
        }
        assert!(errors > 0, "{points}");
    }
}

#[test]
fn identical_chunks_of_a_clipped_record_are_read_after_one_sync_and_a_repeat_is_still_caught() {
    // An offset of 1 V at 1 mV/div puts every sample far off screen: every code clips, so the
    // two 250 000-point chunks are byte-identical and the driver confirms with `*OPC?` that
    // the second one is not a repeat of the first.
    let read = |fault: Fault| {
        let scope = MockScope::new(Dialect::Rigol, plane_source(), 500_000);
        let (link, _) = faulty_link(scope, fault);
        let mut driver = driver_for(Dialect::Rigol, link);
        let mut settings = deep_memory(ScopeSettings::time_of_flight(1, 1));
        settings.vertical.volts_per_div = 1e-3;
        settings.vertical.offset_v = 1.0;
        driver.configure(&settings).map_err(|e| e.to_string())?;
        driver
            .acquire(1, Duration::from_millis(50))
            .map(|w| w.raw)
            .map_err(|e| e.to_string())
    };
    let clean = read(trickle()).unwrap();
    assert_eq!(clean.len(), 500_000);
    assert!(clean.iter().all(|&c| c == clean[0]), "every code clipped");
    assert_eq!(clean[..250_000], clean[250_000..]);
    // The sync is sent for the clipped record, and only for it.
    let syncs = |offset_v: f64| {
        struct Lines(MockScope, Arc<std::sync::Mutex<Vec<u8>>>);
        impl Write for Lines {
            fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
                self.1.lock().unwrap().extend_from_slice(buf);
                self.0.write(buf)
            }
            fn flush(&mut self) -> io::Result<()> {
                Ok(())
            }
        }
        impl Read for Lines {
            fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
                self.0.read(buf)
            }
        }
        let sent = Arc::new(std::sync::Mutex::new(Vec::new()));
        let scope = MockScope::new(Dialect::Rigol, plane_source(), 500_000);
        let link = MemoryTransport::new(Lines(scope, sent.clone()), "mock::lines");
        let mut driver = driver_for(Dialect::Rigol, link);
        let mut settings = deep_memory(ScopeSettings::time_of_flight(1, 1));
        settings.vertical.volts_per_div = 1e-3;
        settings.vertical.offset_v = offset_v;
        driver.configure(&settings).unwrap();
        driver.acquire(1, Duration::from_millis(50)).unwrap();
        let text = String::from_utf8_lossy(&sent.lock().unwrap()).to_string();
        text.lines().filter(|l| *l == "*OPC?").count()
    };
    assert_eq!(syncs(1.0), 1);
    assert_eq!(syncs(0.0), 0);
    // Commands: 3 channel + 2 timebase + 4 trigger + 1 averaging, :SING, polls, the readout;
    // repeat each reply in turn: the same bytes or an error naming the device, never a shift
    // that passes unseen (here a shift would give the same bytes, which is right).
    let mut errors = 0;
    for n in 1..30 {
        match read(Fault::RepeatedReply(n)) {
            Ok(raw) => assert!(raw == clean, "Repeat({n}) changed the data"),
            Err(message) => {
                errors += 1;
                assert!(message.contains("mock::faulty"), "{message}");
            }
        }
    }
    assert!(errors > 0);
}

/// A mock whose received lines are kept, for checking what a driver sent.
struct Recorded(MockScope, Arc<std::sync::Mutex<Vec<u8>>>);

impl Write for Recorded {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.1.lock().unwrap().extend_from_slice(buf);
        self.0.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Read for Recorded {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf)
    }
}

#[test]
fn every_dialect_records_the_settings_the_instrument_applied() {
    for dialect in Dialect::ALL {
        let mut scope = mock_driver(dialect, 10_000);
        let mut asked = ScopeSettings::time_of_flight(1, 3);
        // Between two 1-2-5 steps: the DS1000Z and SDS X-E round to theirs, InfiniiVision
        // and MSO4 keep a fine scale (to three digits here).
        asked.timebase.seconds_per_div = 7.3e-9;
        asked.vertical.volts_per_div = 0.0437;
        asked.vertical.offset_v = -0.01;
        asked.trigger.level_v = 0.002;
        scope.configure(&asked).unwrap();
        let applied = scope.read_back(&asked).unwrap();
        let (time, volts, averages) = match dialect {
            // 7.3 ns is nearer 10 ns (x 1.37) than 5 ns (/ 1.46) in ratio.
            Dialect::Rigol => (10e-9, 0.05, 4),
            Dialect::Siglent => (10e-9, 0.05, 4),
            Dialect::Keysight | Dialect::Tektronix => (7.3e-9, 0.0437, 3),
        };
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
        assert!(
            close(applied.timebase.seconds_per_div, time),
            "{dialect}: {applied:?}"
        );
        assert!(
            close(applied.vertical.volts_per_div, volts),
            "{dialect}: {applied:?}"
        );
        assert_eq!(applied.averages, averages, "{dialect}");
        assert!(close(applied.vertical.offset_v, -0.01), "{dialect}");
        assert!(close(applied.trigger.level_v, 0.002), "{dialect}");
        assert!(close(applied.timebase.delay_s, 20e-9), "{dialect}");
        // The record follows the applied time base: its span is the screen's.
        let w = scope.acquire(1, Duration::from_secs(1)).unwrap();
        let h = hardware(dialect);
        assert_eq!(w.len(), h.record_points(time, 10_000), "{dialect}");
        assert!(scope.drain_errors().unwrap().is_empty(), "{dialect}");
    }
}

#[test]
fn an_impossible_setting_is_refused_before_anything_is_sent_naming_the_limit() {
    let cases = [
        (
            Dialect::Rigol,
            1e3,
            0.05,
            1,
            "a DS1054Z is at most 50 s/div",
        ),
        (
            Dialect::Rigol,
            5e-9,
            20.0,
            1,
            "a DS1054Z offers 1 mV to 10 V/div",
        ),
        (Dialect::Rigol, 5e-9, 0.05, 2048, "averages at most 1024"),
        (
            Dialect::Siglent,
            5e-10,
            0.05,
            1,
            "a SDS1202X-E is at fastest 1 ns/div",
        ),
        (
            Dialect::Keysight,
            5e-9,
            6.0,
            1,
            "a DSOX3024T offers 1 mV to 5 V/div",
        ),
        (
            Dialect::Tektronix,
            5e3,
            0.05,
            1,
            "a MSO44 is at most 1000 s/div",
        ),
    ];
    for (dialect, seconds_per_div, volts_per_div, averages, limit) in cases {
        let sent = Arc::new(std::sync::Mutex::new(Vec::new()));
        let scope = MockScope::new(dialect, plane_source(), 1_000);
        let mut driver = driver_for(
            dialect,
            MemoryTransport::new(Recorded(scope, sent.clone()), "mock::recorded"),
        );
        let mut settings = ScopeSettings::time_of_flight(1, averages);
        settings.timebase.seconds_per_div = seconds_per_div;
        settings.vertical.volts_per_div = volts_per_div;
        let error = driver.configure(&settings).unwrap_err().to_string();
        assert!(error.contains(limit), "{dialect}: {error}");
        assert!(
            sent.lock().unwrap().is_empty(),
            "{dialect}: something was sent"
        );
    }
}

#[test]
fn an_offset_beyond_the_scales_range_is_refused_per_dialect_before_anything_is_sent() {
    // (dialect, volts/div, offset refused, the limit named); each band's edge itself passes.
    let cases = [
        (
            Dialect::Rigol,
            0.05,
            2.5,
            2.0_f64,
            "a DS1054Z at 50 mV/div offsets at most +-2 V",
        ),
        (
            Dialect::Siglent,
            0.5,
            -25.0,
            20.0,
            "a SDS1202X-E at 500 mV/div offsets at most +-20 V",
        ),
        (
            Dialect::Keysight,
            0.005,
            2.5,
            2.0,
            "a DSOX3024T at 5 mV/div offsets at most +-2 V",
        ),
        (
            Dialect::Tektronix,
            0.05,
            -1.5,
            1.0,
            "a MSO44 at 50 mV/div offsets at most +-1 V",
        ),
    ];
    for (dialect, volts_per_div, offset, edge, limit) in cases {
        let sent = Arc::new(std::sync::Mutex::new(Vec::new()));
        let scope = MockScope::new(dialect, plane_source(), 1_000);
        let mut driver = driver_for(
            dialect,
            MemoryTransport::new(Recorded(scope, sent.clone()), "mock::recorded"),
        );
        let mut settings = ScopeSettings::time_of_flight(1, 1);
        settings.vertical.volts_per_div = volts_per_div;
        settings.vertical.offset_v = offset;
        let error = driver.configure(&settings).unwrap_err().to_string();
        assert!(error.contains(limit), "{dialect}: {error}");
        assert!(
            sent.lock().unwrap().is_empty(),
            "{dialect}: something was sent"
        );
        settings.vertical.offset_v = edge.copysign(offset);
        driver
            .configure(&settings)
            .unwrap_or_else(|e| panic!("{dialect}: the band's edge was refused: {e}"));
    }
}

#[test]
fn the_error_queue_is_read_oldest_first_until_no_error() {
    for dialect in Dialect::ALL {
        let scope = MockScope::new(dialect, plane_source(), 1_000)
            .with_error_after_shot(1, "-310,\"System error; injected\"".to_string());
        let mut driver = driver_for(dialect, MemoryTransport::new(scope, "mock::errors"));
        driver
            .configure(&ScopeSettings::time_of_flight(1, 1))
            .unwrap();
        assert!(driver.drain_errors().unwrap().is_empty(), "{dialect}");
        driver.acquire(1, Duration::from_secs(1)).unwrap();
        // The driver's own commands raised none: only the injected entry is there.
        let errors: Vec<i32> = driver
            .drain_errors()
            .unwrap()
            .into_iter()
            .map(|e| e.code)
            .collect();
        assert_eq!(errors, [-310], "{dialect}");
        assert!(driver.drain_errors().unwrap().is_empty(), "{dialect}");
    }
}

/// Send `query` to `scope` and read its one-line reply.
fn ask(scope: &mut MockScope, query: &str) -> String {
    scope.write_all(format!("{query}\n").as_bytes()).unwrap();
    let mut reply = vec![0u8; scope.pending_reply_bytes()];
    if !reply.is_empty() {
        let n = scope.read(&mut reply).unwrap();
        reply.truncate(n);
    }
    let text = String::from_utf8(reply).unwrap();
    assert!(
        text.ends_with('\n') && text.matches('\n').count() == 1,
        "{query}: {text:?}"
    );
    text.trim_end().to_string()
}

#[test]
fn every_mock_answers_the_queries_third_party_clients_send_at_connect() {
    // What libsigrok's rigol-ds, ngscopeclient's drivers and PyVISA scripts ask when they
    // connect (channel, time base, trigger, acquisition and waveform settings), each with the
    // reply a scope at power-on gives where its form matters to them.
    let rigol: &[(&str, Option<&str>)] = &[
        (":CHAN1:DISP?", Some("1")),
        (":CHAN2:DISP?", Some("0")),
        (":CHAN1:COUP?", Some("DC")),
        (":CHAN1:PROB?", Some("1.000000e+00")),
        (":CHAN1:BWL?", Some("OFF")),
        (":CHAN1:RANGE?", None),
        (":CHAN1:SCAL?", None),
        (":CHAN1:OFFS?", Some("0.000000e+00")),
        (":CHAN1:INV?", Some("0")),
        (":TIM:SCAL?", Some("5.000000e-09")),
        (":TIM:MAIN:SCAL?", Some("5.000000e-09")),
        (":TIM:OFFS?", Some("2.000000e-08")),
        (":TIM:MODE?", Some("MAIN")),
        (":TRIG:MODE?", Some("EDGE")),
        (":TRIG:SWE?", Some("AUTO")),
        (":TRIG:COUP?", Some("DC")),
        (":TRIG:STAT?", Some("AUTO")),
        (":TRIG:EDG:SOUR?", Some("CHAN1")),
        (":TRIG:EDGE:SOUR?", Some("CHAN1")),
        (":TRIG:EDGE:SLOP?", Some("POS")),
        (":TRIG:EDGE:LEV?", Some("0.000000e+00")),
        (":ACQ:TYPE?", Some("NORM")),
        (":ACQ:AVER?", Some("2")),
        (":ACQ:MDEP?", Some("1000")),
        (":ACQ:SRAT?", None),
        (":WAV:SOUR?", Some("CHAN1")),
        (":WAV:MODE?", Some("NORM")),
        (":WAV:FORM?", Some("BYTE")),
        (":WAV:STAR?", Some("1")),
        (":WAV:STOP?", Some("1200")),
        (":WAV:PRE?", None),
        (":WAV:XINC?", None),
        (":WAV:XOR?", None),
        (":WAV:XREF?", Some("0")),
        (":WAV:YINC?", None),
        (":WAV:YOR?", Some("0")),
        (":WAV:YREF?", Some("127")),
        ("*OPC?", Some("1")),
        ("*ESR?", Some("0")),
        ("*STB?", Some("0")),
    ];
    let siglent: &[(&str, Option<&str>)] = &[
        ("C1:VDIV?", None),
        ("C1:OFST?", Some("C1:OFST 0E0V")),
        ("C1:TRA?", None),
        ("C1:CPL?", Some("C1:CPL D1M")),
        ("C1:BWL?", Some("C1:BWL OFF")),
        ("C1:ATTN?", None),
        ("TDIV?", Some("TDIV 5E-9S")),
        ("TRDL?", None),
        ("SARA?", None),
        ("SANU? C1", None),
        ("ACQW?", Some("ACQW SAMPLING")),
        ("C1:TRSL?", Some("C1:TRSL POS")),
        ("C1:TRLV?", Some("C1:TRLV 0E0V")),
        ("MSIZ?", Some("MSIZ 14M")),
        ("SAST?", None),
    ];
    let keysight: &[(&str, Option<&str>)] = &[
        (":CHANnel1:SCALe?", None),
        (":CHAN1:OFFS?", Some("+0e0")),
        (":CHAN1:DISP?", Some("1")),
        (":CHAN1:COUP?", Some("DC")),
        (":CHAN1:BWL?", Some("0")),
        (":CHAN1:IMP?", Some("ONEM")),
        (":CHAN1:PROB?", None),
        (":TIM:SCAL?", Some("+5e-9")),
        (":TIM:RANG?", None),
        (":TIM:POS?", Some("+2e-8")),
        (":TIM:MODE?", Some("MAIN")),
        (":TRIG:MODE?", Some("EDGE")),
        (":TRIG:SWE?", Some("AUTO")),
        (":TRIG:EDGE:SOUR?", Some("CHAN1")),
        (":TRIG:EDGE:SLOP?", Some("POS")),
        (":TRIG:EDGE:LEV?", Some("+0e0")),
        (":ACQ:TYPE?", Some("NORM")),
        (":ACQ:COUN?", Some("+2")),
        (":ACQ:SRAT?", None),
        (":WAV:SOUR?", Some("CHAN1")),
        (":WAV:FORM?", Some("BYTE")),
        (":WAV:POIN:MODE?", Some("NORM")),
        (":WAV:POIN?", None),
        (":WAV:PRE?", None),
        (":OPER:COND?", Some("+0")),
    ];
    let tektronix: &[(&str, Option<&str>)] = &[
        ("CH1:SCAle?", None),
        ("CH1:OFFSet?", Some("0E0")),
        ("CH1:COUPling?", Some("DC")),
        ("SELect:CH1?", None),
        ("HORizontal:SCAle?", Some("5E-9")),
        ("HORizontal:DELay:TIMe?", Some("2E-8")),
        ("HORizontal:RECOrdlength?", None),
        ("TRIGger:A:TYPe?", Some("EDG")),
        ("TRIGger:A:EDGE:SOUrce?", Some("CH1")),
        ("TRIGger:A:EDGE:SLOpe?", Some("RIS")),
        ("TRIGger:A:LEVel:CH1?", Some("0E0")),
        ("ACQuire:MODe?", Some("SAMPLE")),
        ("ACQuire:NUMAVg?", Some("2")),
        ("ACQuire:STATE?", None),
        ("ACQuire:STOPAfter?", Some("RUNST")),
        ("DATa:SOUrce?", Some("CH1")),
        ("DATa:ENCdg?", Some("RIB")),
        ("WFMOutpre?", None),
    ];
    for (dialect, queries) in [
        (Dialect::Rigol, rigol),
        (Dialect::Siglent, siglent),
        (Dialect::Keysight, keysight),
        (Dialect::Tektronix, tektronix),
    ] {
        let mut scope = MockScope::new(dialect, plane_source(), 1_000);
        for (query, expected) in queries {
            let reply = ask(&mut scope, query);
            if let Some(expected) = expected {
                assert_eq!(&reply, expected, "{dialect} {query}");
            }
        }
        // None of them put anything in the error queue.
        assert_eq!(ask(&mut scope, ":SYST:ERR?"), "0,\"No error\"", "{dialect}");
    }
}
