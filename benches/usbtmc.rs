//! The in-memory USBTMC path: reading a 24 MB reply (a 24-million-point BYTE waveform) through
//! the USBTMC host and the emulated device (12-byte headers, 1 MiB transfers, 512-byte
//! packets), beside a baseline in the same run: the same bytes through the plain in-memory
//! transport with no framing. Measures what the framing and its emulation cost the mock tests;
//! it says nothing about real USB, whose bus is far slower than either.
//!
//! `cargo bench --bench usbtmc`; the figures are written up in BENCHMARKS.md.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::io::{Read, Write};
use std::time::Duration;
use tprf::device::transport::memory::MemoryTransport;
use tprf::device::transport::usbtmc::UsbtmcTransport;
use tprf::test_support::emulated_usbtmc::{EmulatedConfig, EmulatedUsbtmc};
use tprf::test_support::scripted::ScriptedInstrument;

const REPLY_BYTES: usize = 24_000_000;

fn waveform() -> Vec<u8> {
    (0..REPLY_BYTES).map(|i| (i % 251) as u8).collect()
}

fn scripted(reply: &[u8]) -> ScriptedInstrument {
    let mut instrument = ScriptedInstrument::new();
    instrument.queue_reply(reply.to_vec());
    instrument
}

fn read_everything(link: &mut impl Read, into: &mut Vec<u8>) {
    into.clear();
    let mut chunk = vec![0u8; 1 << 16];
    while into.len() < REPLY_BYTES {
        let n = link.read(&mut chunk).expect("read");
        into.extend_from_slice(&chunk[..n]);
    }
}

fn usbtmc(c: &mut Criterion) {
    let reply = waveform();
    let mut received = Vec::with_capacity(REPLY_BYTES);
    let mut group = c.benchmark_group("read-24MB");
    group.sample_size(10);
    group.throughput(Throughput::Bytes(REPLY_BYTES as u64));

    group.bench_function("baseline: memory transport, no framing", |b| {
        b.iter_batched(
            || MemoryTransport::new(scripted(&reply), "mock::bench"),
            |mut link| {
                link.write_all(b":WAV:DATA?\n").unwrap();
                read_everything(&mut link, &mut received);
                black_box(&received);
            },
            BatchSize::LargeInput,
        )
    });

    group.bench_function("usbtmc host + emulated device, 512-byte packets", |b| {
        b.iter_batched(
            || {
                let device = EmulatedUsbtmc::new(scripted(&reply), EmulatedConfig::default());
                UsbtmcTransport::open(device, "USB0::bench", Duration::from_secs(5)).unwrap()
            },
            |mut link| {
                link.write_all(b":WAV:DATA?\n").unwrap();
                read_everything(&mut link, &mut received);
                black_box(&received);
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
    assert!(
        received == reply,
        "the bytes that came through are the bytes sent"
    );
}

criterion_group!(benches, usbtmc);
criterion_main!(benches);
