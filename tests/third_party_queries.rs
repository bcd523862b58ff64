//! Third-party clients' query sets against the mock scopes, over TCP as those clients connect:
//! the sequences ngscopeclient's drivers (libscopehal) send, read from their source and written
//! here as fixtures. For each dialect done, every query gets exactly one reply, each reply
//! parses the way the driver parses it, settable values read back as set, and the error queue
//! drained afterwards says there was no error.
//!
//! The Rigol fixture is scopehal's `RigolOscilloscope.cpp` (ngscopeclient/scopehal at
//! 0c6b2f41), the path it takes for a DS1000Z (protocol `DS`: a model `DS<digits>` whose seventh
//! character is not `D` or `E`).
//!
//! The Tektronix fixture is scopehal's `TektronixOscilloscope.cpp` (same commit) on the path it
//! takes for the mock's MSO44: the driver knows the MSO5 and MSO6 families by the model's first
//! four characters and takes its generic path for anything else, an MSO4 series scope included.

use std::io::{BufRead, BufReader, ErrorKind, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, OnceLock};
use std::time::Duration;
use tprf::device::scope::Dialect;
use tprf::mock::server::{ServerLimits, serve_one};
use tprf::mock::{MockScope, MockSource};

fn plane_source() -> Arc<MockSource> {
    static SOURCE: OnceLock<Arc<MockSource>> = OnceLock::new();
    SOURCE
        .get_or_init(|| Arc::new(MockSource::from_scene(None, 1).unwrap()))
        .clone()
}

/// One TCP connection to a mock served on a loopback port, as a raw-socket SCPI client
/// (scopehal's `SCPISocketTransport`) has it: commands out with a newline, replies read as
/// lines or as definite-length blocks.
struct Session {
    writer: TcpStream,
    reader: BufReader<TcpStream>,
}

impl Session {
    fn start(scope: MockScope) -> Session {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let address = listener.local_addr().unwrap();
        std::thread::spawn(move || {
            if let Ok((stream, _)) = listener.accept() {
                let _ = serve_one(stream, scope, ServerLimits::default());
            }
        });
        let writer = TcpStream::connect(address).unwrap();
        writer
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        let reader = BufReader::new(writer.try_clone().unwrap());
        Session { writer, reader }
    }

    fn send(&mut self, command: &str) {
        self.writer
            .write_all(format!("{command}\n").as_bytes())
            .unwrap();
    }

    /// The one line `query` is answered with (a query left unanswered fails on the timeout).
    fn ask(&mut self, query: &str) -> String {
        self.send(query);
        let mut line = String::new();
        match self.reader.read_line(&mut line) {
            Ok(n) if n > 0 && line.ends_with('\n') => line.trim_end().to_string(),
            other => panic!("{query}: no reply line ({other:?}, read {line:?})"),
        }
    }

    /// An IEEE 488.2 definite-length block (`#NLLLL` then the bytes), as a Rigol sends its
    /// `:WAV:DATA?`, and the newline after it, which scopehal reads and drops.
    fn block(&mut self, query: &str) -> Vec<u8> {
        self.send(query);
        let mut head = [0u8; 2];
        self.reader.read_exact(&mut head).unwrap();
        assert_eq!(head[0], b'#', "{query}: no block header: {head:?}");
        let digits = usize::from(head[1] - b'0');
        assert!((1..=9).contains(&digits), "{query}: header {head:?}");
        let mut length = vec![0u8; digits];
        self.reader.read_exact(&mut length).unwrap();
        let length: usize = std::str::from_utf8(&length).unwrap().parse().unwrap();
        let mut data = vec![0u8; length + 1];
        self.reader.read_exact(&mut data).unwrap();
        assert_eq!(
            data.pop(),
            Some(b'\n'),
            "{query}: no newline after the block"
        );
        data
    }

    /// Nothing more comes: no query was answered twice, no command answered at all.
    fn assert_quiet(&mut self) {
        self.writer
            .set_read_timeout(Some(Duration::from_millis(300)))
            .unwrap();
        let mut byte = [0u8; 1];
        match self.reader.read(&mut byte) {
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            other => panic!("an unasked reply is waiting: {other:?} {byte:?}"),
        }
    }

    /// Drain the error queue with `:SYST:ERR?` until its "no error" entry (the one every
    /// dialect's mock writes `0,"No error"`): the entries before it.
    fn drain_errors(&mut self) -> Vec<String> {
        let mut errors = Vec::new();
        loop {
            let entry = self.ask(":SYST:ERR?");
            if entry == "0,\"No error\"" {
                return errors;
            }
            assert!(
                errors.len() < 100,
                "the error queue never empties: {errors:?}"
            );
            errors.push(entry);
        }
    }
}

/// How the driver reads a reply, as its source does.
#[derive(Debug, Clone)]
enum Reply {
    /// `sscanf("%lf")` / `%f` / `stof`: a number. Checked strictly: the whole reply must be one
    /// (sscanf would also take a number followed by text, which a scope does not send here).
    Number,
    /// Compared with one of these strings (the driver's `if(reply == "...")` chain).
    OneOf(&'static [&'static str]),
    /// A setting read back: exactly this text.
    Is(&'static str),
    /// A numeric setting read back: this value (relative 1e-9: the mock writes 7 digits, and
    /// every value set here has fewer).
    Near(f64),
    /// Checked by a driver-specific parser (an identity, a preamble).
    Parsed(fn(&str) -> Result<(), String>),
}

#[derive(Debug, Clone)]
enum Step {
    /// A command the driver sends without reading anything back.
    Send(String),
    /// A query and how the driver reads its reply.
    Ask(String, Reply),
    /// scopehal's Rigol `AcquireData` for one channel: `WAV:SOUR`, `WAV:PRE?`, then chunks
    /// of at most `max_points` by `WAV:STAR`/`WAV:STOP`/`WAV:DATA?` until the preamble's
    /// point count is read.
    RigolWaveform {
        source: &'static str,
        max_points: usize,
    },
    /// scopehal's agilent `PollTrigger` after `SING`: `:OPER:COND?` (read with `atoi`) until
    /// its bit 3 (Run) clears, which the driver takes as triggered; at most `polls` times.
    KeysightWaitTriggered { polls: usize },
    /// scopehal's agilent `AcquireData` for one channel: `GetWaveformPreamble` (`:WAV:SOUR`,
    /// `:WAV:PRE?`) then `GetWaveformData` (`:WAV:SOUR`, `:WAV:DATA?`), whose byte count must
    /// be the preamble's point count (the driver logs an error otherwise).
    KeysightWaveform { source: &'static str },
    /// scopehal's siglent `PollTrigger` after `TRIG_MODE SINGLE`: `SAMPLE_STATUS?` until
    /// `Stop` (armed and stopped: triggered); at most `polls` times.
    SiglentWaitTriggered { polls: usize },
    /// scopehal's Tektronix `PollTrigger` after `ACQ:STATE ON`: `TRIG:STATE?` until `SAV`
    /// (the acquisition saved: triggered), `ARM` and `REA` meaning still waiting; at most
    /// `polls` times.
    TektronixWaitTriggered { polls: usize },
    /// scopehal's siglent `AcquireData` (X-E path) for one channel: `Cn:WAVEFORM? DAT2`, read
    /// as its `ReadWaveformBlock` does (skip to `#`, a definite-length block) and the two
    /// newlines after it.
    SiglentWaveform { channel: u8 },
}

fn send(command: impl Into<String>) -> Step {
    Step::Send(command.into())
}

fn ask(query: impl Into<String>, reply: Reply) -> Step {
    Step::Ask(query.into(), reply)
}

fn check(query: &str, reply: &str, how: &Reply) -> Result<(), String> {
    let number = || {
        reply
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{reply:?} is not a number"))
    };
    match how {
        Reply::Number => number().map(|_| ()),
        Reply::OneOf(options) if options.contains(&reply) => Ok(()),
        Reply::OneOf(options) => Err(format!("{reply:?} is none of {options:?}")),
        Reply::Is(expected) if reply == *expected => Ok(()),
        Reply::Is(expected) => Err(format!("{reply:?} read back, {expected:?} set")),
        Reply::Near(expected) => {
            let v = number()?;
            if (v - expected).abs() <= 1e-9 * expected.abs().max(1e-30) {
                Ok(())
            } else {
                Err(format!("{v} read back, {expected} set"))
            }
        }
        Reply::Parsed(parse) => parse(reply),
    }
    .map_err(|e| format!("{query}: {e}"))
}

/// Run `steps` against `scope`; then the error queue must be empty and nothing else pending.
fn run(scope: MockScope, steps: &[Step]) {
    let mut session = Session::start(scope);
    let mut failures = Vec::new();
    for step in steps {
        match step {
            Step::Send(command) => session.send(command),
            Step::Ask(query, how) => {
                let reply = session.ask(query);
                if let Err(e) = check(query, &reply, how) {
                    failures.push(e);
                }
            }
            Step::RigolWaveform { source, max_points } => {
                if let Err(e) = rigol_waveform(&mut session, source, *max_points) {
                    failures.push(e);
                }
            }
            Step::KeysightWaitTriggered { polls } => {
                if let Err(e) = keysight_wait_triggered(&mut session, *polls) {
                    failures.push(e);
                }
            }
            Step::KeysightWaveform { source } => {
                if let Err(e) = keysight_waveform(&mut session, source) {
                    failures.push(e);
                }
            }
            Step::SiglentWaitTriggered { polls } => {
                if let Err(e) = siglent_wait_triggered(&mut session, *polls) {
                    failures.push(e);
                }
            }
            Step::SiglentWaveform { channel } => {
                if let Err(e) = siglent_waveform(&mut session, *channel) {
                    failures.push(e);
                }
            }
            Step::TektronixWaitTriggered { polls } => {
                if let Err(e) = tektronix_wait_triggered(&mut session, *polls) {
                    failures.push(e);
                }
            }
        }
    }
    let errors = session.drain_errors();
    session.assert_quiet();
    assert!(
        failures.is_empty() && errors.is_empty(),
        "replies the driver would misread: {failures:#?}\nerror queue after the sequence: {errors:#?}"
    );
}

/// `*IDN?` as `SCPIDevice` parses it (`%[^,],%[^,],%[^,],%s`: four fields), and the model as
/// `RigolOscilloscope` does: `DS%d`, its seventh character not `D`/`E` (the DS1000Z protocol),
/// the channel count the model number's last digit, which must be 4 for the fixture's channels.
fn rigol_identity(reply: &str) -> Result<(), String> {
    let fields: Vec<&str> = reply.splitn(4, ',').collect();
    if fields.len() != 4 || fields.iter().any(|f| f.is_empty()) || fields[3].contains(' ') {
        return Err(format!("{reply:?} is not four comma-separated fields"));
    }
    let model = fields[1];
    let number: String = model
        .strip_prefix("DS")
        .unwrap_or("")
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    let number: u32 = number
        .parse()
        .map_err(|_| format!("model {model:?} is not DS<number>"))?;
    if model.len() < 7 || matches!(model.as_bytes()[6], b'D' | b'E') {
        return Err(format!(
            "model {model:?} takes the DS1000D/E path, not DS1000Z"
        ));
    }
    if number % 10 != 4 {
        return Err(format!(
            "model {model:?} has {} channels, not 4",
            number % 10
        ));
    }
    Ok(())
}

/// `WAV:PRE?` as scopehal scans it: `%d,%d,%zu,%d,%lf,%lf,%lf,%lf,%lf,%lf`, its x increment not
/// zero (a zero one the driver drops the waveform for). The point count, when it parses.
fn rigol_preamble_points(reply: &str) -> Result<usize, String> {
    let fields: Vec<&str> = reply.split(',').collect();
    if fields.len() != 10 {
        return Err(format!("{} fields in {reply:?}, not 10", fields.len()));
    }
    for f in &fields[..4] {
        f.parse::<i64>()
            .map_err(|_| format!("{f:?} in {reply:?} is not an integer"))?;
    }
    for f in &fields[4..] {
        f.parse::<f64>()
            .map_err(|_| format!("{f:?} in {reply:?} is not a number"))?;
    }
    if fields[4].parse::<f64>() == Ok(0.0) {
        return Err(format!("x increment 0 in {reply:?}"));
    }
    Ok(fields[2].parse().unwrap())
}

fn rigol_waveform(session: &mut Session, source: &str, max_points: usize) -> Result<(), String> {
    session.send(&format!("WAV:SOUR {source}"));
    let preamble = session.ask("WAV:PRE?");
    let points = rigol_preamble_points(&preamble).map_err(|e| format!("WAV:PRE?: {e}"))?;
    // The driver skips the first two fields; they say whether the mock kept what the connect
    // set: format 0 (BYTE, one byte a point, which the block length is checked against) and
    // type 2 (RAW: the memory, not the 1200-point screen).
    if !preamble.starts_with("0,2,") {
        return Err(format!(
            "WAV:PRE?: {preamble:?} is not BYTE format, RAW mode"
        ));
    }
    let mut read = 0;
    let mut chunks = 0;
    while read < points {
        // One-based and inclusive, as the driver writes them.
        session.send(&format!("WAV:STAR {}", read + 1));
        session.send(&format!("WAV:STOP {}", (read + max_points).min(points)));
        let data = session.block("WAV:DATA?");
        if data.is_empty() {
            return Err(format!("WAV:DATA? ran out after {read} of {points} points"));
        }
        if data.len() > max_points {
            return Err(format!(
                "a block of {} points, over {max_points}",
                data.len()
            ));
        }
        read += data.len();
        chunks += 1;
    }
    if read != points {
        return Err(format!("{read} points read, the preamble said {points}"));
    }
    eprintln!("{source}: {points} points in {chunks} chunks of at most {max_points}");
    Ok(())
}

/// ngscopeclient's query set for a DS1000Z, in the order its driver sends it.
fn rigol_ds1000z_sequence() -> Vec<Step> {
    let mut steps = vec![
        // SCPIDevice::SCPIDevice.
        ask("*IDN?", Reply::Parsed(rigol_identity)),
        // RigolOscilloscope::RigolOscilloscope, protocol DS.
        send(":WAV:FORM BYTE"),
        send(":WAV:MODE RAW"),
        send(":TIM:VERN ON"),
    ];
    // What the GUI asks of each channel when it opens the scope: IsChannelEnabled,
    // GetChannelCoupling, GetChannelAttenuation, GetChannelBandwidthLimit (no leading colon
    // in the driver), GetChannelVoltageRange (`:RANGE?` on protocol DS), GetChannelOffset.
    for n in 1..=4 {
        steps.extend([
            ask(format!(":CHAN{n}:DISP?"), Reply::OneOf(&["0", "1"])),
            ask(
                format!(":CHAN{n}:COUP?"),
                Reply::OneOf(&["AC", "DC", "GND"]),
            ),
            ask(format!(":CHAN{n}:PROB?"), Reply::Number),
            ask(format!("CHAN{n}:BWL?"), Reply::OneOf(&["20M", "OFF"])),
            ask(format!(":CHAN{n}:RANGE?"), Reply::Number),
            ask(format!(":CHAN{n}:OFFS?"), Reply::Number),
        ]);
    }
    steps.extend([
        // GetSampleRate, GetSampleDepth, GetTriggerOffset.
        ask(":ACQ:SRAT?", Reply::Number),
        ask(":ACQ:MDEP?", Reply::Number),
        ask(":TIM:MAIN:OFFS?", Reply::Number),
        // PullTrigger, PullEdgeTrigger (the source must name one of its channels).
        ask(":TRIG:MODE?", Reply::Is("EDGE")),
        ask(
            ":TRIG:EDGE:SOUR?",
            Reply::OneOf(&["CHAN1", "CHAN2", "CHAN3", "CHAN4"]),
        ),
        ask(":TRIG:EDGE:LEV?", Reply::Number),
        ask(":TRIG:EDGE:SLOPE?", Reply::OneOf(&["POS", "NEG", "RFAL"])),
        // PollTrigger.
        ask(
            ":TRIG:STAT?",
            Reply::OneOf(&["TD", "RUN", "WAIT", "AUTO", "STOP"]),
        ),
        // The setters, with the argument forms the driver writes (std::to_string: six
        // decimals), each read back by the query the driver uses for it.
        send(":CHAN2:DISP ON"),
        ask(":CHAN2:DISP?", Reply::Is("1")),
        send(":CHAN2:COUP AC"),
        ask(":CHAN2:COUP?", Reply::Is("AC")),
        send("CHAN2:PROB 10"),
        ask(":CHAN2:PROB?", Reply::Near(10.0)),
        send("CHAN2:BWL 20M"),
        ask("CHAN2:BWL?", Reply::Is("20M")),
        send(":CHAN2:RANGE 8.000000"),
        ask(":CHAN2:RANGE?", Reply::Near(8.0)),
        send(":CHAN2:OFFS 0.250000"),
        ask(":CHAN2:OFFS?", Reply::Near(0.25)),
        send(":CHAN2:COUP DC"),
        ask(":CHAN2:COUP?", Reply::Is("DC")),
        send("CHAN2:BWL OFF"),
        ask("CHAN2:BWL?", Reply::Is("OFF")),
        send(":CHAN2:DISP OFF"),
        ask(":CHAN2:DISP?", Reply::Is("0")),
        // SetSampleRate writes the time base (depth / rate / 10), SetTriggerOffset the
        // delay; the driver reads the delay back through GetTriggerOffset.
        send(":TIM:SCAL 0.000100"),
        ask(":TIM:SCAL?", Reply::Near(1e-4)),
        send(":TIM:MAIN:OFFS 0.000020"),
        ask(":TIM:MAIN:OFFS?", Reply::Near(2e-5)),
        ask(":ACQ:SRAT?", Reply::Number),
        ask(":ACQ:MDEP?", Reply::Number),
        // PushEdgeTrigger, then PullEdgeTrigger.
        send(":TRIG:MODE EDGE"),
        send(":TRIG:EDGE:SOUR CHAN2"),
        send("TRIG:EDGE:LEV 0.500000"),
        send(":TRIG:EDGE:SLOPE NEG"),
        ask(":TRIG:MODE?", Reply::Is("EDGE")),
        ask(":TRIG:EDGE:SOUR?", Reply::Is("CHAN2")),
        ask(":TRIG:EDGE:LEV?", Reply::Near(0.5)),
        ask(":TRIG:EDGE:SLOPE?", Reply::Is("NEG")),
        send(":TRIG:EDGE:SLOPE RFAL"),
        ask(":TRIG:EDGE:SLOPE?", Reply::Is("RFAL")),
        send(":TRIG:EDGE:SOUR CHAN1"),
        send("TRIG:EDGE:LEV 0.000000"),
        send(":TRIG:EDGE:SLOPE POS"),
        ask(":TRIG:EDGE:SOUR?", Reply::Is("CHAN1")),
        ask(":TRIG:EDGE:SLOPE?", Reply::Is("POS")),
        // Start, then PollTrigger until triggered: "TD", or "STOP" after arming.
        send(":SING"),
        send("*WAI"),
        ask(":TRIG:STAT?", Reply::OneOf(&["TD", "STOP"])),
        // AcquireData: each enabled channel's preamble and data in chunks of 250 000 points.
        ask(":CHAN1:DISP?", Reply::Is("1")),
        Step::RigolWaveform {
            source: "CHAN1",
            max_points: 250_000,
        },
        // Re-arm (not one-shot), Stop, ForceTrigger.
        send(":SING"),
        send("*WAI"),
        send(":STOP"),
        send(":TFOR"),
    ]);
    steps
}

#[test]
fn rigol_mock_answers_ngscopeclients_ds1000z_query_set() {
    // 1.2 M points, a DS1000Z depth: at 100 us/div (12 divisions at 1 GSa/s) the record fills
    // it, so the readout takes the driver's several 250 000-point chunks.
    let scope = MockScope::new(Dialect::Rigol, plane_source(), 1_200_000);
    run(scope, &rigol_ds1000z_sequence());
}

#[test]
fn rigol_mock_answers_option_math_and_logic_analyzer_queries_as_a_ds1054z() {
    // Not ngscopeclient's (its DS1000Z path sends none of them; libsigrok's rigol-ds asks
    // `:LA:STAT?` of MSO models only): queries other clients and scripts send, answered as a
    // DS1054Z without options or logic analyzer is read ("0": nothing there), and the DS1000Z
    // guide's settable ones round-tripping (see src/mock/rigol.rs for what is documented).
    let scope = MockScope::new(Dialect::Rigol, plane_source(), 12_000);
    run(
        scope,
        &[
            ask("*OPT?", Reply::Is("0")),
            ask(":LA:STAT?", Reply::Is("0")),
            ask(":MATH:DISP?", Reply::Is("0")),
            send(":MATH:DISP ON"),
            ask(":MATH:DISPlay?", Reply::Is("1")),
            send(":MATH:DISP OFF"),
            ask(":MATH:DISP?", Reply::Is("0")),
            ask(":TIM:VERN?", Reply::Is("0")),
            send(":TIM:VERN ON"),
            ask(":TIM:VERN?", Reply::Is("1")),
            send(":ACQ:MDEP AUTO"),
            ask(":ACQ:MDEP?", Reply::Is("AUTO")),
            send(":ACQ:MDEP 12000"),
            ask(":ACQ:MDEP?", Reply::Is("12000")),
        ],
    );
}

/// `*IDN?` as `SCPIDevice` parses it (four fields), and the model as `AgilentOscilloscope`
/// does: its digits, the last the channel count, which must be 4 for the fixture's channels.
fn keysight_identity(reply: &str) -> Result<(), String> {
    let fields: Vec<&str> = reply.splitn(4, ',').collect();
    if fields.len() != 4 || fields.iter().any(|f| f.is_empty()) || fields[3].contains(' ') {
        return Err(format!("{reply:?} is not four comma-separated fields"));
    }
    let digits: String = fields[1].chars().filter(char::is_ascii_digit).collect();
    match digits.parse::<u64>() {
        Ok(n) if n % 10 == 4 => Ok(()),
        _ => Err(format!("model {:?} does not end in 4 channels", fields[1])),
    }
}

/// `*OPT?` as the agilent driver splits it: the entries before each comma, `0` skipped, each
/// other one at least three characters (it takes `substr(length - 3)`), none `MSO` (the mock
/// is a DSO: an `MSO` entry would make the driver add logic channels it has not).
fn keysight_options(reply: &str) -> Result<(), String> {
    let entries: Vec<&str> = reply.split(',').collect();
    for entry in &entries[..entries.len() - 1] {
        if *entry != "0" && entry.len() < 3 {
            return Err(format!(
                "entry {entry:?} of {reply:?} is too short for the driver"
            ));
        }
        if entry.trim_end_matches("(d)").trim_end_matches('*') == "MSO" {
            return Err(format!("{reply:?} lists MSO"));
        }
    }
    Ok(())
}

/// An NR1 integer as `atoi` reads it, `+` sign allowed.
fn nr1(reply: &str) -> Result<i64, String> {
    reply
        .strip_prefix('+')
        .unwrap_or(reply)
        .parse()
        .map_err(|_| format!("{reply:?} is not an integer"))
}

fn keysight_wait_triggered(session: &mut Session, polls: usize) -> Result<(), String> {
    for _ in 0..polls {
        let condition =
            nr1(&session.ask(":OPER:COND?")).map_err(|e| format!(":OPER:COND?: {e}"))?;
        if condition & (1 << 3) == 0 {
            return Ok(());
        }
    }
    Err(format!("still running after {polls} polls of :OPER:COND?"))
}

fn keysight_waveform(session: &mut Session, source: &str) -> Result<(), String> {
    session.send(&format!(":WAV:SOUR {source}"));
    let preamble = session.ask(":WAV:PRE?");
    // `%u,%u,%zu,%u,%lf,%lf,%lf,%lf,%lf,%lf`; the driver retries a reply under 19 characters.
    let fields: Vec<&str> = preamble.split(',').collect();
    if fields.len() != 10 || preamble.len() < 19 {
        return Err(format!(":WAV:PRE?: {preamble:?} is not ten fields"));
    }
    for f in &fields[..4] {
        nr1(f).map_err(|e| format!(":WAV:PRE?: {e}"))?;
    }
    for f in &fields[4..] {
        f.parse::<f64>()
            .map_err(|_| format!(":WAV:PRE?: {f:?} is not a number"))?;
    }
    let points = nr1(fields[2]).unwrap() as usize;
    session.send(&format!(":WAV:SOUR {source}"));
    let data = session.block(":WAV:DATA?");
    if data.len() != points || points == 0 {
        return Err(format!(
            ":WAV:DATA?: {} bytes, the preamble said {points} points",
            data.len()
        ));
    }
    eprintln!("{source}: {points} points");
    Ok(())
}

/// ngscopeclient's query set for an InfiniiVision, in the order its agilent driver sends it:
/// scopehal's `AgilentOscilloscope.cpp` (ngscopeclient/scopehal at 0c6b2f41).
fn keysight_infiniivision_sequence() -> Vec<Step> {
    let mut steps = vec![
        // SCPIDevice::SCPIDevice, then AgilentOscilloscope::AgilentOscilloscope.
        ask("*IDN?", Reply::Parsed(keysight_identity)),
        ask("*OPT?", Reply::Parsed(keysight_options)),
    ];
    // IsChannelEnabled, GetChannelCoupling (`:COUP?` then `:IMP?`), GetChannelAttenuation
    // (stod), GetChannelBandwidthLimit ("1" is 25 MHz), GetChannelVoltageRange (stof),
    // GetChannelOffset (stof): the hardware names have no leading colon.
    for n in 1..=4 {
        steps.extend([
            ask(format!("CHAN{n}:DISP?"), Reply::OneOf(&["0", "1"])),
            ask(format!("CHAN{n}:COUP?"), Reply::OneOf(&["AC", "DC"])),
            ask(format!("CHAN{n}:IMP?"), Reply::OneOf(&["ONEM", "FIFT"])),
            ask(format!("CHAN{n}:PROB?"), Reply::Number),
            ask(format!("CHAN{n}:BWL?"), Reply::OneOf(&["0", "1"])),
            ask(format!("CHAN{n}:RANGE?"), Reply::Number),
            ask(format!("CHAN{n}:OFFS?"), Reply::Number),
        ]);
    }
    steps.extend([
        // GetSampleRate, GetSampleDepth (both stof).
        ask("ACQUIRE:SRATE?", Reply::Number),
        ask("ACQUIRE:POINTS?", Reply::Number),
        // PullTrigger, PullEdgeTrigger.
        ask("TRIG:MODE?", Reply::Is("EDGE")),
        ask(
            "TRIG:SOUR?",
            Reply::OneOf(&["CHAN1", "CHAN2", "CHAN3", "CHAN4"]),
        ),
        ask("TRIG:LEV?", Reply::Number),
        ask("TRIG:SLOPE?", Reply::OneOf(&["POS", "NEG", "EITH", "ALT"])),
        // EnableChannel, then ConfigureWaveform.
        send("CHAN2:DISP ON"),
        send(":WAV:SOUR CHAN2"),
        send(":WAV:FORM BYTE"),
        send(":WAV:POIN:MODE RAW"),
        ask("CHAN2:DISP?", Reply::Is("1")),
        ask(":WAV:FORM?", Reply::Is("BYTE")),
        ask(":WAV:POIN:MODE?", Reply::Is("RAW")),
        // SetChannelCoupling: DC 50 ohm, then AC 1 Mohm.
        send("CHAN2:COUP DC"),
        send("CHAN2:IMP FIFT"),
        ask("CHAN2:COUP?", Reply::Is("DC")),
        ask("CHAN2:IMP?", Reply::Is("FIFT")),
        send("CHAN2:IMP ONEM"),
        send("CHAN2:COUP AC"),
        ask("CHAN2:COUP?", Reply::Is("AC")),
        ask("CHAN2:IMP?", Reply::Is("ONEM")),
        // SetChannelAttenuation: the probe type first (a smart probe's is fixed), then
        // PushFloat's `%e`.
        ask("CHAN2:PROBE:ID?", Reply::OneOf(&["NONE", "Unknown"])),
        send("CHAN2:PROB 1.000000e+01"),
        ask("CHAN2:PROB?", Reply::Near(10.0)),
        // SetChannelVoltageRange and SetChannelOffset (`%.4f`, the offset negated).
        send("CHAN2:RANGE 8.0000"),
        ask("CHAN2:RANGE?", Reply::Near(8.0)),
        send("CHAN2:OFFS -0.2500"),
        ask("CHAN2:OFFS?", Reply::Near(-0.25)),
        send("CHAN2:DISP OFF"),
        ask("CHAN2:DISP?", Reply::Is("0")),
        // SetSampleRateAndDepth: the time base's range, then each analog channel's points.
        send("TIMEBASE:RANGE 1.000000e-03"),
        send(":WAV:SOUR CHAN1"),
        send(":WAV:POINTS 1000"),
        send(":WAV:SOUR CHAN2"),
        send(":WAV:POINTS 1000"),
        send(":WAV:SOUR CHAN3"),
        send(":WAV:POINTS 1000"),
        send(":WAV:SOUR CHAN4"),
        send(":WAV:POINTS 1000"),
        ask(":TIM:RANG?", Reply::Near(1e-3)),
        ask("ACQUIRE:SRATE?", Reply::Number),
        ask("ACQUIRE:POINTS?", Reply::Number),
        // PushEdgeTrigger, then PullEdgeTrigger.
        send("TRIG:MODE EDGE"),
        send("TRIG:SOURCE CHAN2"),
        send("TRIG:LEV 5.000000e-01"),
        send("TRIG:SLOPE NEG"),
        ask("TRIG:MODE?", Reply::Is("EDGE")),
        ask("TRIG:SOUR?", Reply::Is("CHAN2")),
        ask("TRIG:LEV?", Reply::Near(0.5)),
        ask("TRIG:SLOPE?", Reply::Is("NEG")),
        send("TRIG:SLOPE EITH"),
        ask("TRIG:SLOPE?", Reply::Is("EITH")),
        send("TRIG:SOURCE CHAN1"),
        send("TRIG:LEV 0.000000e+00"),
        send("TRIG:SLOPE POS"),
        ask("TRIG:SOUR?", Reply::Is("CHAN1")),
        ask("TRIG:SLOPE?", Reply::Is("POS")),
        // Start, PollTrigger, AcquireData for the enabled channel, re-arm, Stop, ForceTrigger.
        send("SING"),
        Step::KeysightWaitTriggered { polls: 10 },
        ask("CHAN1:DISP?", Reply::Is("1")),
        Step::KeysightWaveform { source: "CHAN1" },
        send(":SING"),
        send("STOP"),
        send(":SING"),
        send(":TRIG:FORC"),
        Step::KeysightWaitTriggered { polls: 10 },
    ]);
    steps
}

#[test]
fn keysight_mock_answers_ngscopeclients_infiniivision_query_set() {
    let scope = MockScope::new(Dialect::Keysight, plane_source(), 100_000);
    run(scope, &keysight_infiniivision_sequence());
}

/// `*IDN?` as scopehal's siglent `IdentifyHardware` reads it: vendor `Siglent Technologies`,
/// a model `SDS1...` ending in `E` (the X-E protocol), its seventh character the channel count,
/// which must be 2 for the fixture's channels.
fn siglent_identity(reply: &str) -> Result<(), String> {
    let fields: Vec<&str> = reply.splitn(4, ',').collect();
    if fields.len() != 4 || fields[3].contains(' ') {
        return Err(format!("{reply:?} is not four comma-separated fields"));
    }
    let (vendor, model) = (fields[0], fields[1]);
    if vendor != "Siglent Technologies" {
        return Err(format!("vendor {vendor:?} is not the driver's"));
    }
    if !model.starts_with("SDS1") || !model.ends_with('E') {
        return Err(format!("model {model:?} does not take the X-E path"));
    }
    match model.as_bytes().get(6) {
        Some(b'2') => Ok(()),
        other => Err(format!("model {model:?}: channel count {other:?}, not 2")),
    }
}

/// `TRIG_SELECT?` as `PullTrigger` splits it: `EDGE`, then `SR`, then a channel's name.
fn siglent_edge_on_c1(reply: &str) -> Result<(), String> {
    siglent_edge_source(reply, "C1")
}

fn siglent_edge_on_c2(reply: &str) -> Result<(), String> {
    siglent_edge_source(reply, "C2")
}

fn siglent_edge_source(reply: &str, source: &str) -> Result<(), String> {
    let fields: Vec<&str> = reply.split(',').collect();
    match fields.as_slice() {
        ["EDGE", "SR", s, ..] if *s == source => Ok(()),
        _ => Err(format!("{reply:?} is not an edge trigger on {source}")),
    }
}

/// The X-E's acquisition states, which `PollTrigger` compares with.
const SIGLENT_STATES: &[&str] = &["Arm", "Ready", "Auto", "Trig'd", "Stop", "Roll"];

fn siglent_wait_triggered(session: &mut Session, polls: usize) -> Result<(), String> {
    for _ in 0..polls {
        let status = session.ask("SAMPLE_STATUS?");
        check("SAMPLE_STATUS?", &status, &Reply::OneOf(SIGLENT_STATES))?;
        if status == "Stop" {
            return Ok(());
        }
    }
    Err(format!("not stopped after {polls} polls of SAMPLE_STATUS?"))
}

fn siglent_waveform(session: &mut Session, channel: u8) -> Result<(), String> {
    let query = format!("C{channel}:WAVEFORM? DAT2");
    session.send(&query);
    let mut skipped = Vec::new();
    let mut byte = [0u8; 1];
    loop {
        session.reader.read_exact(&mut byte).unwrap();
        if byte[0] == b'#' {
            break;
        }
        skipped.push(byte[0]);
        if skipped.len() == 20 {
            return Err(format!(
                "{query}: no '#' in the first 20 bytes: {skipped:?}"
            ));
        }
    }
    let mut digits = [0u8; 1];
    session.reader.read_exact(&mut digits).unwrap();
    let mut length = vec![0u8; usize::from(digits[0].wrapping_sub(b'0')).min(9)];
    session.reader.read_exact(&mut length).unwrap();
    let length: usize = std::str::from_utf8(&length)
        .ok()
        .and_then(|t| t.parse().ok())
        .ok_or_else(|| format!("{query}: length field {length:?}"))?;
    let mut data = vec![0u8; length + 2];
    session.reader.read_exact(&mut data).unwrap();
    if !data.ends_with(b"\n\n") || length == 0 {
        return Err(format!("{query}: {length} bytes not ended by two newlines"));
    }
    eprintln!(
        "C{channel}: {length} points after {:?}",
        String::from_utf8_lossy(&skipped)
    );
    Ok(())
}

/// ngscopeclient's query set for an SDS1000X-E (protocol `ESERIES`), in the order its siglent
/// driver sends it: scopehal's `SiglentSCPIOscilloscope.cpp` (ngscopeclient/scopehal at
/// 0c6b2f41).
fn siglent_x_e_sequence() -> Vec<Step> {
    let mut steps = vec![
        // IdentifyHardware, then SharedCtorInit: headers off, SetSampleDepth(14000) (which
        // reads the rate and the status first and leaves the trigger stopped), the vertical
        // settings of the two channels, PollTrigger.
        ask("*IDN?", Reply::Parsed(siglent_identity)),
        send("CHDR OFF"),
        ask("SAMPLE_RATE?", Reply::Number),
        ask("SAMPLE_STATUS?", Reply::OneOf(SIGLENT_STATES)),
        send("TRIG_MODE AUTO"),
        send("MEMORY_SIZE 14K"),
        send("TRIG_MODE STOP"),
        ask("C1:VOLT_DIV?", Reply::Number),
        ask("C2:VOLT_DIV?", Reply::Number),
        ask("C1:OFST?", Reply::Number),
        ask("C2:OFST?", Reply::Number),
        ask("SAMPLE_STATUS?", Reply::OneOf(SIGLENT_STATES)),
    ];
    // IsChannelEnabled (anything not starting with OFF is on: a header would read as on),
    // GetChannelCoupling, GetChannelAttenuation (%lf), GetChannelBandwidthLimit ("OFF" or
    // "ON"), IsInverted ("ON").
    for n in 1..=2 {
        steps.extend([
            ask(format!("C{n}:TRACE?"), Reply::OneOf(&["ON", "OFF"])),
            ask(
                format!("C{n}:COUPLING?"),
                Reply::OneOf(&["A50", "D50", "A1M", "D1M", "GND"]),
            ),
            ask(format!("C{n}:ATTENUATION?"), Reply::Number),
            ask(
                format!("C{n}:BANDWIDTH_LIMIT?"),
                Reply::OneOf(&["OFF", "ON"]),
            ),
            ask(format!("C{n}:INVERTSET?"), Reply::OneOf(&["ON", "OFF"])),
        ]);
    }
    steps.extend([
        // GetSampleDepth (a sample depth with its SI letter), PullTrigger and
        // PullEdgeTrigger (level and slope read from C1 whatever the source), GetTriggerOffset.
        ask("MEMORY_SIZE?", Reply::Is("14K")),
        ask("TRIG_SELECT?", Reply::Parsed(siglent_edge_on_c1)),
        ask("C1:TRIG_LEVEL?", Reply::Number),
        ask("C1:TRIG_SLOPE?", Reply::OneOf(&["POS", "NEG", "WINDOW"])),
        ask("TRIG_DELAY?", Reply::Number),
        // The setters, in the driver's argument forms, each read back.
        send(":C2:TRACE ON"),
        ask("C2:TRACE?", Reply::Is("ON")),
        send("C2:COUPLING A1M"),
        ask("C2:COUPLING?", Reply::Is("A1M")),
        send("C2:COUPLING D1M"),
        ask("C2:COUPLING?", Reply::Is("D1M")),
        send("C2:ATTENUATION 10"),
        ask("C2:ATTENUATION?", Reply::Near(10.0)),
        send("BANDWIDTH_LIMIT C2,ON"),
        ask("C2:BANDWIDTH_LIMIT?", Reply::Is("ON")),
        send("BANDWIDTH_LIMIT C2,OFF"),
        ask("C2:BANDWIDTH_LIMIT?", Reply::Is("OFF")),
        send("C2:INVERTSET ON"),
        ask("C2:INVERTSET?", Reply::Is("ON")),
        send("C2:INVERTSET OFF"),
        ask("C2:INVERTSET?", Reply::Is("OFF")),
        send("C2:VOLT_DIV 1.0000"),
        ask("C2:VOLT_DIV?", Reply::Near(1.0)),
        send("C2:OFST -2.50E-01"),
        ask("C2:OFST?", Reply::Near(-0.25)),
        send("C2:TRACE OFF"),
        ask("C2:TRACE?", Reply::Is("OFF")),
        send("TRIG_DELAY 1.00E-06"),
        ask("TRIG_DELAY?", Reply::Near(1e-6)),
        // SetSampleDepth(140000).
        ask("SAMPLE_RATE?", Reply::Number),
        ask("SAMPLE_STATUS?", Reply::OneOf(SIGLENT_STATES)),
        send("TRIG_MODE AUTO"),
        send("MEMORY_SIZE 140K"),
        send("TRIG_MODE STOP"),
        ask("MEMORY_SIZE?", Reply::Is("140K")),
        ask("TRIG_MODE?", Reply::Is("STOP")),
        // PushTrigger (edge): TRSE, then the source's slope and level (`%1.2E`).
        send("TRSE EDGE,SR,C2,HT,OFF"),
        send("C2:TRIG_SLOPE NEG"),
        send("C2:TRIG_LEVEL 5.00E-01"),
        ask("TRIG_SELECT?", Reply::Parsed(siglent_edge_on_c2)),
        ask("C2:TRIG_SLOPE?", Reply::Is("NEG")),
        ask("C2:TRIG_LEVEL?", Reply::Near(0.5)),
        send("C2:TRIG_SLOPE WINDOW"),
        ask("C2:TRIG_SLOPE?", Reply::Is("WINDOW")),
        send("TRSE EDGE,SR,C1,HT,OFF"),
        send("C1:TRIG_SLOPE POS"),
        send("C1:TRIG_LEVEL 0.00E+00"),
        ask("TRIG_SELECT?", Reply::Parsed(siglent_edge_on_c1)),
        ask("C1:TRIG_SLOPE?", Reply::Is("POS")),
        // Start, PollTrigger, AcquireData (the rate, then each enabled channel's DAT2), re-arm,
        // Stop, ForceTrigger.
        send("STOP"),
        send("TRIG_MODE SINGLE"),
        Step::SiglentWaitTriggered { polls: 10 },
        ask("SAMPLE_RATE?", Reply::Number),
        ask("C1:TRACE?", Reply::Is("ON")),
        Step::SiglentWaveform { channel: 1 },
        send("TRIG_MODE SINGLE"),
        send("STOP"),
        send("TRIG_MODE SINGLE"),
        Step::SiglentWaitTriggered { polls: 10 },
    ]);
    steps
}

#[test]
fn siglent_mock_answers_ngscopeclients_sds1000x_e_query_set() {
    let scope = MockScope::new(Dialect::Siglent, plane_source(), 14_000);
    run(scope, &siglent_x_e_sequence());
}

/// `*IDN?` as scopehal's Tektronix driver reads it: four fields (`SCPIDevice`), the vendor
/// `TEKTRONIX` (what `ResynchronizeSCPI` looks for in the replies), the channel count the last
/// digit of the model's digits (4 for the fixture's channels). The model must not start with
/// `MSO5` or `MSO6`: this fixture is the generic path, the one an MSO44 takes.
fn tektronix_identity(reply: &str) -> Result<(), String> {
    let fields: Vec<&str> = reply.splitn(4, ',').collect();
    if fields.len() != 4 || fields.iter().any(|f| f.is_empty()) {
        return Err(format!("{reply:?} is not four comma-separated fields"));
    }
    if !reply.contains("TEKTRONIX") {
        return Err(format!("{reply:?} does not say TEKTRONIX"));
    }
    let model = fields[1];
    if model.starts_with("MSO5") || model.starts_with("MSO6") {
        return Err(format!("model {model:?} takes the MSO5/MSO6 path"));
    }
    let digits: String = model.chars().filter(char::is_ascii_digit).collect();
    match digits.parse::<u64>() {
        Ok(n) if n % 10 == 4 => Ok(()),
        _ => Err(format!("model {model:?} does not end in 4 channels")),
    }
}

/// `LICENSE:APPID?` as the driver reads it: a quoted string (it drops the first and last
/// characters), split at commas into application names.
fn tektronix_app_ids(reply: &str) -> Result<(), String> {
    if reply.len() >= 2 && reply.starts_with('"') && reply.ends_with('"') {
        Ok(())
    } else {
        Err(format!("{reply:?} is not a quoted string"))
    }
}

/// `ALLEV?` with nothing to report: event 0 alone.
fn tektronix_no_events(reply: &str) -> Result<(), String> {
    match reply.split_once(',') {
        Some(("0", text))
            if text.starts_with('"')
                && text.ends_with('"')
                && !text[1..text.len() - 1].contains('"') =>
        {
            Ok(())
        }
        _ => Err(format!("{reply:?} is not the empty event queue")),
    }
}

/// The trigger states `PollTrigger` and `PeekTriggerArmed` compare with, and the manual's others.
const TEKTRONIX_STATES: &[&str] = &["ARM", "AUTO", "REA", "SAV", "TRIG"];

fn tektronix_wait_triggered(session: &mut Session, polls: usize) -> Result<(), String> {
    for _ in 0..polls {
        let status = session.ask("TRIG:STATE?");
        check("TRIG:STATE?", &status, &Reply::OneOf(TEKTRONIX_STATES))?;
        if status == "SAV" {
            return Ok(());
        }
    }
    Err(format!("not saved after {polls} polls of TRIG:STATE?"))
}

/// ngscopeclient's query set for a Tektronix scope it does not know by family (an MSO44), in
/// the order its driver sends it: scopehal's `TektronixOscilloscope.cpp` (ngscopeclient/scopehal
/// at 0c6b2f41), generic path. On that path the channel getters (coupling, attenuation,
/// bandwidth, range, offset) return placeholders without asking, and `AcquireData` reads no
/// waveform (its generic branch is commented out at that commit): the driver sends nothing for
/// them, so nothing of them is here.
fn tektronix_generic_sequence() -> Vec<Step> {
    let mut steps = vec![
        // SCPIDevice::SCPIDevice.
        ask("*IDN?", Reply::Parsed(tektronix_identity)),
    ];
    // ResynchronizeSCPI, twice: two *CLS, then a PRBS-3 of *IDN? (1, a reply with TEKTRONIX)
    // and HOR:MODE:RECO? (0, "should return a number"), every reply read.
    for _ in 0..2 {
        steps.extend([send("*CLS"), send("*CLS")]);
        for bit in [1, 0, 1, 1, 1, 0, 0] {
            steps.push(if bit == 1 {
                ask("*IDN?", Reply::Parsed(tektronix_identity))
            } else {
                ask("HOR:MODE:RECO?", Reply::Number)
            });
        }
    }
    steps.extend([
        // The constructor: headers off, then the generic path's compound messages, then the
        // licensed applications (DVM and AFG are looked for).
        send("HEAD 0"),
        send("DATA:ENC RIB;WID 1"),
        send("DATA:SOURCE CH1, CH2, CH3, CH4;START 0; STOP 100000"),
        send("ACQ:STOPA SEQ;REPE 1"),
        ask("LICENSE:APPID?", Reply::Parsed(tektronix_app_ids)),
        // Not the driver's: each part of those compound messages landed on its full header
        // (`WID` is DATA:WIDth, `REPE` is ACQuire:REPEt), read back with headers off.
        ask("DATA:ENC?", Reply::Is("RIB")),
        ask("DATA:WID?", Reply::Near(1.0)),
        ask("DATA:SOU?", Reply::Is("CH1")),
        ask("DATA:START?", Reply::Is("1")),
        ask("DATA:STOP?", Reply::Number),
        ask("ACQ:STOPA?", Reply::Is("SEQ")),
        ask("ACQ:REPE?", Reply::Is("1")),
        // StartSingleTrigger, PollTrigger until SAV; AcquireData sends nothing on this path and,
        // one shot, does not re-arm.
        send("ACQ:STATE ON"),
        Step::TektronixWaitTriggered { polls: 10 },
        // Start (not one shot): arm, poll, AcquireData's re-arm `ACQ:STATE ON`, then
        // PeekTriggerArmed, which takes REA as armed.
        send("ACQ:STATE ON"),
        Step::TektronixWaitTriggered { polls: 10 },
        send("ACQ:STATE ON"),
        ask("TRIG:STATE?", Reply::Is("REA")),
        // Stop; the state read back (not the driver's: its PollTrigger answers "stopped"
        // without asking once it is not armed).
        send("ACQ:STATE STOP"),
        ask("TRIG:STATE?", Reply::Is("SAV")),
        // ForceTrigger on an armed scope: saved at once.
        send("ACQ:STATE ON"),
        send("TRIG FORC"),
        Step::TektronixWaitTriggered { polls: 1 },
        // Tek's own status reporting, drained clean (then `run` drains :SYST:ERR?).
        ask("*ESR?", Reply::Is("0")),
        ask("ALLEV?", Reply::Parsed(tektronix_no_events)),
    ]);
    steps
}

#[test]
fn tektronix_mock_answers_ngscopeclients_generic_query_set_as_an_mso44() {
    let scope = MockScope::new(Dialect::Tektronix, plane_source(), 100_000);
    run(scope, &tektronix_generic_sequence());
}
