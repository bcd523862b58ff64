//! Device throughput: decoding a 24-million-point BYTE waveform to volts (beside a plain
//! byte-to-f32 cast of the same bytes), and reading a 1-million-point record from the TCP mock
//! scope through a driver (beside moving the same number of bytes over a loopback socket with no
//! parsing, in the same run).
//!
//! `cargo bench --bench devices`; the figures are written up in BENCHMARKS.md.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use tprf::device::mock::server::{ServerLimits, serve};
use tprf::device::mock::signal::SignalModel;
use tprf::device::mock::{MockScope, MockSource};
use tprf::device::resource::Host;
use tprf::device::scope::{
    Dialect, Oscilloscope, SampleEncoding, ScopeSettings, VoltsFormula, decode_volts,
    decode_volts_into, driver_for,
};
use tprf::device::transport::tcp::TcpTransport;
use tprf::render::rng::SampleRng;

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

/// A server that answers every line with `bytes` raw bytes: the transfer with nothing around it.
fn byte_pump(bytes: usize) -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(stream) = stream else { continue };
            std::thread::spawn(move || {
                let _ = stream.set_nodelay(true);
                let payload = vec![0x5a; bytes];
                let mut writer = stream.try_clone().unwrap();
                let mut lines = BufReader::new(stream);
                let mut line = String::new();
                while lines.read_line(&mut line).map(|n| n > 0).unwrap_or(false) {
                    if writer.write_all(&payload).is_err() {
                        return;
                    }
                    line.clear();
                }
            });
        }
    });
    port
}

fn mock_server(dialect: Dialect) -> u16 {
    let source = Arc::new(MockSource::from_scene(None, SignalModel::default()).unwrap());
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

fn tcp_capture(c: &mut Criterion) {
    let host = Host::Ip("127.0.0.1".parse().unwrap());
    let mut group = c.benchmark_group("tcp-1M-points");
    group.sample_size(30);
    group.throughput(Throughput::Bytes(RECORD_POINTS as u64));
    for dialect in [Dialect::Rigol, Dialect::Keysight] {
        let port = mock_server(dialect);
        let link = TcpTransport::connect(&host, port, Duration::from_secs(5)).unwrap();
        let mut scope = driver_for(dialect, link);
        scope
            .configure(&ScopeSettings::time_of_flight(1, 1))
            .unwrap();
        // One acquisition (the simulation happens here), then the record is read again and
        // again: what is measured is the readout a capture does per shot.
        let first = scope.acquire(1, Duration::from_secs(5)).unwrap();
        assert_eq!(first.len(), RECORD_POINTS);
        group.bench_function(format!("{dialect}: preamble + data, raw"), |b| {
            b.iter(|| black_box(scope.read_raw(1).unwrap()))
        });
        group.bench_function(format!("{dialect}: preamble + data + decode"), |b| {
            b.iter(|| black_box(scope.read_waveform(1).unwrap()))
        });
    }
    let port = byte_pump(RECORD_POINTS);
    let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    stream.set_nodelay(true).unwrap();
    let mut buffer = vec![0u8; RECORD_POINTS];
    group.bench_function("baseline: the same bytes, no parsing", |b| {
        b.iter(|| {
            stream.write_all(b"go\n").unwrap();
            stream.read_exact(&mut buffer).unwrap();
            black_box(&buffer);
        })
    });
    group.finish();
}

criterion_group!(benches, decode, tcp_capture);
criterion_main!(benches);
