//! Device throughput: decoding a 24-million-point BYTE waveform to volts (beside a plain
//! byte-to-f32 cast of the same bytes), and reading a 1-million-point record from the TCP mock
//! scope through a driver (beside moving the same bytes over a loopback socket with no parsing,
//! in one round trip and in the driver's own round trips, and beside the driver against a replay
//! of the recorded bytes, in the same run).
//!
//! `cargo bench --bench devices`; the figures are written up in BENCHMARKS.md.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::collections::VecDeque;
use std::hint::black_box;
use std::io::{self, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tprf::device::resource::Host;
use tprf::device::scope::{
    Dialect, Oscilloscope, SampleEncoding, ScopeSettings, VoltsFormula, decode_volts,
    decode_volts_into, driver_for,
};
use tprf::device::transport::memory::MemoryTransport;
use tprf::device::transport::tcp::TcpTransport;
use tprf::mock::server::{ServerLimits, serve};
use tprf::mock::{MockScope, MockSource};
use tprf::random::SampleRng;

const DECODE_POINTS: usize = 24_000_000;
const RECORD_POINTS: usize = 1_000_000;

fn decode(c: &mut Criterion) {
    let mut rng = SampleRng::new(7, 0, 0);
    let raw: Vec<u8> = (0..DECODE_POINTS).map(|_| rng.next_u64() as u8).collect();
    let formula = VoltsFormula::Rigol {
        y_increment: 4e-3,
        y_origin: 0.0,
        y_reference: 127.0,
    };
    let mut group = c.benchmark_group("decode-24M-byte");
    group.sample_size(20);
    group.throughput(Throughput::Bytes(DECODE_POINTS as u64));
    // Into a buffer kept between records (what a stream of shots can do), and into a fresh
    // allocation each time (what `Waveform::from_raw` does: the first touch of 96 MB of new
    // pages is part of its cost).
    let mut volts = Vec::with_capacity(DECODE_POINTS);
    group.bench_function("volts into a kept buffer", |b| {
        b.iter(|| {
            decode_volts_into(black_box(&raw), SampleEncoding::U8, &formula, &mut volts).unwrap();
            black_box(&volts);
        })
    });
    group.bench_function("volts into a new allocation", |b| {
        b.iter(|| black_box(decode_volts(black_box(&raw), SampleEncoding::U8, &formula).unwrap()))
    });
    let mut cast = Vec::with_capacity(DECODE_POINTS);
    group.bench_function("baseline: cast bytes to f32 into a kept buffer", |b| {
        b.iter(|| {
            cast.clear();
            cast.extend(black_box(&raw).iter().map(|&x| f32::from(x)));
            black_box(&cast);
        })
    });
    group.finish();
}

/// 100 us/div: a span of 1 ms or more, which every dialect's top rate fills with the 1 000 000
/// points of memory (at a fast time base a scope records only the screen at its top rate).
fn deep_memory() -> ScopeSettings {
    let mut settings = ScopeSettings::time_of_flight(1, 1);
    settings.timebase.seconds_per_div = 100e-6;
    settings
}

/// What one readout exchanges: each command line the driver sends, in order, with the bytes
/// the instrument answered to it (empty for a command with no reply).
type Exchange = Vec<(Vec<u8>, Arc<[u8]>)>;

/// A connection's first readout (a driver may check something once per connection: the
/// Siglent driver checks the wave descriptor against `VDIV?`/`OFST?`), then the readout every
/// later one repeats, which is what the benchmark times; and how many bytes each of the driver's
/// writes held in that steady readout (its lines may share a write).
#[derive(Clone)]
struct Script {
    first: Exchange,
    steady: Exchange,
    steady_writes: Vec<usize>,
}

/// The steady readout as the driver moved it over the socket: each write's bytes, with the reply
/// bytes to the lines that write completed (empty when it holds only commands with no reply).
/// The driver reads those before it writes again, so each non-empty reply is one round trip.
fn round_trips(script: &Script) -> Vec<(Vec<u8>, Vec<u8>)> {
    let request: Vec<u8> = script
        .steady
        .iter()
        .flat_map(|(l, _)| l.iter().copied())
        .collect();
    let mut steps = Vec::new();
    let (mut start, mut line, mut line_end) = (0, 0, 0);
    for &written in &script.steady_writes {
        let end = start + written;
        let mut reply = Vec::new();
        while line < script.steady.len() && line_end + script.steady[line].0.len() <= end {
            line_end += script.steady[line].0.len();
            reply.extend_from_slice(&script.steady[line].1);
            line += 1;
        }
        steps.push((request[start..end].to_vec(), reply));
        start = end;
    }
    assert_eq!(
        start,
        request.len(),
        "the writes do not add up to the lines"
    );
    assert_eq!(line, script.steady.len());
    steps
}

/// A mock scope behind a recorder: the driver's lines and the mock's replies, line by line,
/// kept in `log` (with the size of each write) once it is set. The mock is shared, so a second driver can read the
/// shot a first one took.
struct Recorder {
    scope: Arc<Mutex<MockScope>>,
    line: Vec<u8>,
    queued: VecDeque<u8>,
    log: Arc<Mutex<Option<(Exchange, Vec<usize>)>>>,
}

impl Write for Recorder {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if let Some((_, writes)) = self.log.lock().unwrap().as_mut()
            && !buf.is_empty()
        {
            writes.push(buf.len());
        }
        for &b in buf {
            self.line.push(b);
            if b == b'\n' {
                let line = std::mem::take(&mut self.line);
                let mut reply = Vec::new();
                {
                    let mut scope = self.scope.lock().unwrap();
                    scope.write_all(&line)?;
                    scope.write_replies_to(&mut reply)?;
                }
                self.queued.extend(&reply);
                if let Some((script, _)) = self.log.lock().unwrap().as_mut() {
                    script.push((line, reply.into()));
                }
            }
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Read for Recorder {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.queued.is_empty() {
            return Err(io::ErrorKind::TimedOut.into());
        }
        let n = buf.len().min(self.queued.len());
        for (slot, b) in buf.iter_mut().zip(self.queued.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }
}

/// The exchanges of a raw readout of `dialect` (after a shot), recorded against a mock in
/// memory: a fresh driver's first readout, and its second.
fn record_readout(dialect: Dialect, source: Arc<MockSource>) -> Script {
    let scope = Arc::new(Mutex::new(MockScope::new(dialect, source, RECORD_POINTS)));
    let log = Arc::new(Mutex::new(None));
    let connect = || {
        let recorder = Recorder {
            scope: scope.clone(),
            line: Vec::new(),
            queued: VecDeque::new(),
            log: log.clone(),
        };
        driver_for(dialect, MemoryTransport::new(recorder, "record"))
    };
    let mut setup = connect();
    setup.configure(&deep_memory()).unwrap();
    setup.acquire(1, Duration::from_secs(5)).unwrap();
    let mut scope = connect();
    let mut readout = || {
        *log.lock().unwrap() = Some((Vec::new(), Vec::new()));
        let (_, raw) = scope.read_raw(1).unwrap();
        assert_eq!(raw.len(), RECORD_POINTS);
        log.lock().unwrap().take().unwrap()
    };
    let (first, _) = readout();
    let (steady, steady_writes) = readout();
    Script {
        first,
        steady,
        steady_writes,
    }
}

/// Accept connections on a loopback port, each served on its own thread by `serve`, as the
/// mock's server does: the baselines and the mock pay the same threads and sockets.
fn serve_loopback(serve: impl Fn(TcpStream) + Send + Sync + 'static) -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let serve = Arc::new(serve);
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(stream) = stream else { continue };
            stream.set_nodelay(true).unwrap();
            let serve = serve.clone();
            std::thread::spawn(move || serve(stream));
        }
    });
    port
}

/// A server that answers each step's reply bytes once it has received the step's number of
/// request bytes, the steps in turn and over again: no parsing, only counting. One step is a
/// readout's bytes in one round trip; the steps of `round_trips` are the driver's own exchange.
fn byte_pump(steps: Vec<(usize, Vec<u8>)>) -> u16 {
    assert!(steps.iter().all(|(request, _)| *request > 0));
    serve_loopback(move |mut stream| {
        let mut incoming = vec![0u8; 64 * 1024];
        let (mut received, mut next) = (0, 0);
        loop {
            match stream.read(&mut incoming) {
                Ok(0) | Err(_) => return,
                Ok(n) => received += n,
            }
            while received >= steps[next].0 {
                received -= steps[next].0;
                let reply = &steps[next].1;
                next = (next + 1) % steps.len();
                if !reply.is_empty() && stream.write_all(reply).is_err() {
                    return;
                }
            }
        }
    })
}

/// A client for `byte_pump`: writes each step's request bytes in one write and reads its reply
/// with `read_exact` into the next part of one kept buffer the size of the readout's replies.
fn pump_client(steps: Vec<(Vec<u8>, Vec<u8>)>) -> Box<dyn FnMut()> {
    let port = byte_pump(steps.iter().map(|(q, r)| (q.len(), r.clone())).collect());
    let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    stream.set_nodelay(true).unwrap();
    let steps: Vec<(Vec<u8>, usize)> = steps.into_iter().map(|(q, r)| (q, r.len())).collect();
    let mut buffer = vec![0u8; steps.iter().map(|(_, r)| r).sum()];
    Box::new(move || {
        let mut at = 0;
        for (request, reply) in &steps {
            stream.write_all(request).unwrap();
            stream.read_exact(&mut buffer[at..at + reply]).unwrap();
            at += reply;
        }
        black_box(&buffer);
    })
}

/// A server that replays `script` (lines checked, replies prepared once): the first readout
/// once, then the steady one over and over: the driver's readout with the mock's work taken out.
fn replay_server(script: Script) -> u16 {
    serve_loopback(move |mut stream| {
        let mut incoming = vec![0u8; 64 * 1024];
        let mut line = Vec::new();
        let mut next = 0;
        loop {
            let n = match stream.read(&mut incoming) {
                Ok(0) | Err(_) => return,
                Ok(n) => n,
            };
            for &b in &incoming[..n] {
                line.push(b);
                if b == b'\n' {
                    let (expected, reply) = match script.first.get(next) {
                        Some(step) => step,
                        None => {
                            let k = (next - script.first.len()) % script.steady.len();
                            &script.steady[k]
                        }
                    };
                    assert_eq!(&line, expected, "the driver left the recorded script");
                    next += 1;
                    line.clear();
                    if !reply.is_empty() && stream.write_all(reply).is_err() {
                        return;
                    }
                }
            }
        }
    })
}

fn mock_server(dialect: Dialect, source: Arc<MockSource>) -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let make = Arc::new(move || MockScope::new(dialect, source.clone(), RECORD_POINTS));
    std::thread::spawn(move || {
        serve(
            listener,
            make,
            ServerLimits::default(),
            Arc::new(AtomicBool::new(false)),
        )
    });
    port
}

fn connect_driver(dialect: Dialect, port: u16) -> Box<dyn Oscilloscope> {
    let host = Host::Ip("127.0.0.1".parse().unwrap());
    let link = TcpTransport::connect(&host, port, Duration::from_secs(5)).unwrap();
    driver_for(dialect, link)
}

/// One dialect's five ways of reading the record, each on connections of its own: the strict
/// baseline (one round trip), the matched baseline (the driver's round trips), the driver against
/// the replay server, against the mock (raw), and decoded.
fn readout_variants(
    dialect: Dialect,
    script: &Script,
    source: &Arc<MockSource>,
) -> Vec<Box<dyn FnMut()>> {
    let steps = round_trips(script);
    let (request, reply) = steps
        .iter()
        .fold((Vec::new(), Vec::new()), |(mut q, mut r), s| {
            q.extend_from_slice(&s.0);
            r.extend_from_slice(&s.1);
            (q, r)
        });
    let strict = pump_client(vec![(request, reply)]);
    let matched = pump_client(steps);
    let mut replayed = connect_driver(dialect, replay_server(script.clone()));
    let replay: Box<dyn FnMut()> = Box::new(move || {
        black_box(replayed.read_raw(1).unwrap());
    });
    // One acquisition each (the simulation happens here), then the record is read again and
    // again: what is measured is the readout a capture does per shot.
    let mut scope = connect_driver(dialect, mock_server(dialect, source.clone()));
    scope.configure(&deep_memory()).unwrap();
    assert_eq!(
        scope.acquire(1, Duration::from_secs(5)).unwrap().len(),
        RECORD_POINTS
    );
    let mut decoding = connect_driver(dialect, mock_server(dialect, source.clone()));
    decoding.configure(&deep_memory()).unwrap();
    decoding.acquire(1, Duration::from_secs(5)).unwrap();
    let mock_raw: Box<dyn FnMut()> = Box::new(move || {
        black_box(scope.read_raw(1).unwrap());
    });
    let mock_decoded: Box<dyn FnMut()> = Box::new(move || {
        black_box(decoding.read_waveform(1).unwrap());
    });
    vec![strict, matched, replay, mock_raw, mock_decoded]
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// A 1 000 000-point readout over loopback TCP, five ways per dialect: the strict baseline (the
/// readout's bytes both ways, one round trip, no parsing), the matched baseline (the same bytes
/// in the driver's own writes and round trips, no parsing), the driver against a server
/// replaying the recorded exchange (driver cost without the mock's), the driver against the
/// mock server (raw, and decoded to volts). The machine is shared (2 cores, other builds), so
/// each variant is timed in pairs with each baseline (the matched baseline with the strict one),
/// back to back, in many rounds with the order of each pair alternating: a pair's ratio sees the
/// same load on both sides. A time is the mean over `ITERS` readouts; the table gives medians
/// over rounds of the times and of the pairs' ratios.
fn tcp_capture(_: &mut Criterion) {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    if !filters.is_empty() && !filters.iter().any(|f| "tcp-1M-points".contains(f.as_str())) {
        return;
    }
    const SESSIONS: usize = 5;
    const ROUNDS: usize = 9;
    const ITERS: usize = 10;
    let source = Arc::new(MockSource::from_scene(None, 1).unwrap());
    let scripts: Vec<(Dialect, Script)> = Dialect::ALL
        .into_iter()
        .map(|dialect| {
            let script = record_readout(dialect, source.clone());
            let steady = &script.steady;
            let sent: usize = steady.iter().map(|(l, _)| l.len()).sum();
            let answered: usize = steady.iter().map(|(_, r)| r.len()).sum();
            let replies = steady.iter().filter(|(_, r)| !r.is_empty()).count();
            let trips = round_trips(&script);
            let trip_count = trips.iter().filter(|(_, r)| !r.is_empty()).count();
            let first_trips = script.first.iter().filter(|(_, r)| !r.is_empty()).count();
            eprintln!(
                "{dialect}: one readout sends {sent} bytes in {} lines and {} writes and gets {answered} bytes in {replies} replies, {trip_count} round trips (a connection's first readout: {first_trips} replies)",
                steady.len(),
                trips.len()
            );
            (dialect, script)
        })
        .collect();
    let names = [
        "strict baseline: the same bytes, one round trip, no parsing",
        "matched baseline: the same exchange (writes, round trips), no parsing",
        "driver against a replay of the recorded bytes, raw",
        "driver against the mock, raw",
        "driver against the mock, decoded to volts",
    ];
    let started = std::time::SystemTime::now();
    let load_before = load_average();
    // One untimed readout first: switching sockets and server threads costs the first readout
    // after a switch cold caches and wake-ups, the same for both sides of a pair.
    let time = |run: &mut Box<dyn FnMut()>| {
        run();
        let t = Instant::now();
        for _ in 0..ITERS {
            run();
        }
        t.elapsed().as_secs_f64() / ITERS as f64
    };
    // (baseline, variant) pairs timed back to back: every variant beside the strict baseline
    // (0), and beside the matched one (1).
    const VARIANTS: usize = 5;
    let pairs: Vec<(usize, usize)> = (1..VARIANTS)
        .map(|v| (0, v))
        .chain((2..VARIANTS).map(|v| (1, v)))
        .collect();
    // times[dialect][variant] over every pair it was in, ratios[dialect][baseline][variant] of
    // each pair's variant to the baseline timed beside it.
    let mut times: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); VARIANTS]; scripts.len()];
    let mut ratios: Vec<Vec<Vec<Vec<f64>>>> =
        vec![vec![vec![Vec::new(); VARIANTS]; 2]; scripts.len()];
    // Fresh connections each session: the kernel tunes each socket's buffers on its own, and a
    // connection that happened to stay small should be one session of several, not the result.
    for _ in 0..SESSIONS {
        let mut variants: Vec<Vec<Box<dyn FnMut()>>> = scripts
            .iter()
            .map(|(dialect, script)| readout_variants(*dialect, script, &source))
            .collect();
        for _ in 0..2 {
            // Warm-up: connections, buffers, the mock's cached codes.
            for list in &mut variants {
                for run in list.iter_mut() {
                    run();
                }
            }
        }
        for round in 0..ROUNDS {
            for (d, list) in variants.iter_mut().enumerate() {
                for &(base, v) in &pairs {
                    let (low, high) = list.split_at_mut(v);
                    let (b, t) = if round % 2 == 0 {
                        let b = time(&mut low[base]);
                        (b, time(&mut high[0]))
                    } else {
                        let t = time(&mut high[0]);
                        (time(&mut low[base]), t)
                    };
                    times[d][base].push(b);
                    times[d][v].push(t);
                    ratios[d][base][v].push(t / b);
                }
            }
        }
    }
    let since_epoch = started
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    println!(
        "tcp-1M-points: {SESSIONS} sessions of {ROUNDS} rounds, each variant {ITERS} readouts beside {ITERS} of each baseline, started at unix time {since_epoch}, load average {load_before} before, {} after",
        load_average()
    );
    println!(
        "| dialect | measurement | median per readout | median ratio to strict baseline | median ratio to matched baseline |"
    );
    println!("| --- | --- | --- | --- | --- |");
    for (d, (dialect, _)) in scripts.iter().enumerate() {
        for (v, name) in names.iter().enumerate() {
            let mut ratio = |base: usize| match v.cmp(&base) {
                std::cmp::Ordering::Equal => "1".to_string(),
                std::cmp::Ordering::Less => "-".to_string(),
                std::cmp::Ordering::Greater => format!("{:.2}", median(&mut ratios[d][base][v])),
            };
            let (strict, matched) = (ratio(0), ratio(1));
            println!(
                "| {dialect} | {name} | {:.0} us | {strict} | {matched} |",
                median(&mut times[d][v]) * 1e6
            );
        }
    }
}

criterion_group!(benches, decode, tcp_capture);
criterion_main!(benches);
