//! The TMF882x driver's register sequences against a mock I2C bus: each expected transaction is
//! written out here from the ams host driver's protocol (addresses, commands, checksums), so a
//! driver that writes a wrong register, value or order fails the mock.

use embedded_hal::i2c::{ErrorKind, NoAcknowledgeSource};
use embedded_hal_mock::eh1::delay::NoopDelay;
use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};
use tprf_firmware_core::tmf882x::{AssembleError, Tmf882x, Tmf882xConfig, Tmf882xError};

const A: u8 = 0x41;

fn driver(expect: &[T]) -> Tmf882x<Mock, NoopDelay> {
    Tmf882x::new(Mock::new(expect), NoopDelay::new(), A)
}

fn done(d: Tmf882x<Mock, NoopDelay>) {
    let (mut i2c, _) = d.release();
    i2c.done();
}

#[test]
fn power_on_sets_pon_and_waits_for_cpu_ready() {
    let mut d = driver(&[
        T::write_read(A, vec![0xE0], vec![0x00]),
        T::write(A, vec![0xE0, 0x01]),
        // One discarded read, then not ready twice, then ready (bit 6).
        T::write_read(A, vec![0xE0], vec![0x01]),
        T::write_read(A, vec![0xE0], vec![0x01]),
        T::write_read(A, vec![0xE0], vec![0x01]),
        T::write_read(A, vec![0xE0], vec![0x41]),
    ]);
    d.power_on().unwrap();
    done(d);
}

#[test]
fn cpu_that_never_gets_ready_is_an_error_not_a_hang() {
    let mut expect = vec![
        T::write_read(A, vec![0xE0], vec![0x00]),
        T::write(A, vec![0xE0, 0x01]),
        T::write_read(A, vec![0xE0], vec![0x01]),
    ];
    for _ in 0..30 {
        expect.push(T::write_read(A, vec![0xE0], vec![0x01]));
    }
    let mut d = driver(&expect);
    assert_eq!(d.power_on(), Err(Tmf882xError::CpuNotReady));
    done(d);
}

#[test]
fn no_sensor_on_the_bus_is_an_i2c_error() {
    let nak = ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address);
    let mut d = driver(&[T::write_read(A, vec![0xE0], vec![0x00]).with_error(nak)]);
    assert_eq!(d.power_on(), Err(Tmf882xError::I2c(nak)));
    done(d);
}

/// Bootloader command frame: cmd, len, data, !(sum of cmd, len and data).
fn bl(cmd: u8, data: &[u8]) -> Vec<u8> {
    let mut v = vec![0x08, cmd, data.len() as u8];
    v.extend_from_slice(data);
    let sum: u32 = v[1..].iter().map(|b| *b as u32).sum();
    v.push(!(sum as u8));
    v
}

#[test]
fn download_from_the_bootloader() {
    // 130 bytes: one full 128-byte chunk and a 2-byte one.
    let image: Vec<u8> = (0..130u32).map(|i| (i * 7) as u8).collect();
    let ok = vec![0x00, 0x00, 0xFF];
    let mut d = driver(&[
        T::write_read(A, vec![0x00], vec![0x80]),
        // ADDR_RAM 0x0000: 0x43, 2, 0, 0, !(0x45) = 0xBA.
        T::write(A, vec![0x08, 0x43, 0x02, 0x00, 0x00, 0xBA]),
        T::write_read(A, vec![0x08], ok.clone()),
        T::write(A, bl(0x41, &image[..128])),
        // Busy once, then OK: the driver polls.
        T::write_read(A, vec![0x08], vec![0x01, 0x00, 0xFE]),
        T::write_read(A, vec![0x08], ok.clone()),
        T::write(A, bl(0x41, &image[128..])),
        T::write_read(A, vec![0x08], ok.clone()),
        // RAMREMAP_RESET: 0x11, 0, !(0x11) = 0xEE; no status, the app id answers.
        T::write(A, vec![0x08, 0x11, 0x00, 0xEE]),
        T::write_read(A, vec![0x00], vec![0x03, 0x04, 0x00, 0x00]),
    ]);
    d.start_application(Some(&image), 0x0000).unwrap();
    done(d);
}

#[test]
fn application_already_running_needs_no_image() {
    let mut d = driver(&[T::write_read(A, vec![0x00], vec![0x03])]);
    d.start_application(None, 0).unwrap();
    done(d);
}

#[test]
fn bootloader_without_an_image_is_refused() {
    let mut d = driver(&[T::write_read(A, vec![0x00], vec![0x80])]);
    assert_eq!(d.start_application(None, 0), Err(Tmf882xError::NoImage));
    done(d);
}

#[test]
fn bootloader_error_status_is_reported() {
    let mut expect = vec![T::write(A, vec![0x08, 0x43, 0x02, 0x00, 0x00, 0xBA])];
    for _ in 0..30 {
        expect.push(T::write_read(A, vec![0x08], vec![0x04, 0x00, 0xFB]));
    }
    let mut d = driver(&expect);
    assert_eq!(
        d.download(&[], 0),
        Err(Tmf882xError::Bootloader {
            command: 0x43,
            status: 0x04
        })
    );
    done(d);
}

#[test]
fn configure_writes_the_common_page() {
    let mut d = driver(&[
        T::write(A, vec![0x08, 0x16]),
        T::write_read(A, vec![0x08], vec![0x00]),
        T::write_read(A, vec![0x20], vec![0x16]),
        // period 33 ms = 0x0021, 537 kilo-iterations = 0x0219, little endian.
        T::write(A, vec![0x24, 0x21, 0x00, 0x19, 0x02]),
        T::write(A, vec![0x34, 0x01]),
        T::write(A, vec![0x39, 0x01]),
        T::write(A, vec![0x08, 0x15]),
        T::write_read(A, vec![0x08], vec![0x00]),
    ]);
    d.configure(&Tmf882xConfig {
        period_ms: 33,
        kilo_iterations: 537,
        spad_map: 1,
    })
    .unwrap();
    done(d);
}

#[test]
fn wrong_config_page_is_reported() {
    let mut d = driver(&[
        T::write(A, vec![0x08, 0x16]),
        T::write_read(A, vec![0x08], vec![0x00]),
        T::write_read(A, vec![0x20], vec![0x19]),
    ]);
    let cfg = Tmf882xConfig {
        period_ms: 33,
        kilo_iterations: 537,
        spad_map: 1,
    };
    assert_eq!(
        d.configure(&cfg),
        Err(Tmf882xError::ConfigPage { found: 0x19 })
    );
    done(d);
}

fn subpacket(number: u8, fill: impl Fn(usize) -> u8) -> Vec<u8> {
    let mut p = vec![0x81, 0, 0, 0, number, 128, 0];
    p.extend((0..128).map(fill));
    p
}

#[test]
fn measurement_and_thirty_subpackets_make_one_frame() {
    // counts[channel][bin] = channel << 16 | bin << 8 | (bin ^ channel): each byte slice distinct.
    let byte = |n: usize, bin: usize| -> u8 {
        let (ch, slice) = (n % 10, n / 10);
        let v = ((ch as u32) << 16) | ((bin as u32) << 8) | (bin ^ ch) as u32;
        (v >> (8 * slice)) as u8
    };
    let mut expect = vec![
        T::write(A, vec![0xE1, 0xFF]),
        T::write_read(A, vec![0xE2], vec![0x00]),
        T::write(A, vec![0xE2, 0x0A]),
        T::write(A, vec![0x08, 0x10]),
        T::write_read(A, vec![0x08], vec![0x01]),
        // Nothing pending yet.
        T::write_read(A, vec![0xE1], vec![0x00]),
    ];
    for n in 0..30u8 {
        expect.push(T::write_read(A, vec![0xE1], vec![0x08]));
        expect.push(T::write(A, vec![0xE1, 0x08]));
        expect.push(T::write_read(
            A,
            vec![0x20],
            subpacket(n, |bin| byte(n as usize, bin)),
        ));
    }
    let mut d = driver(&expect);
    d.start_measurement().unwrap();
    assert_eq!(d.poll().unwrap(), None);
    for n in 0..30 {
        let r = d.poll().unwrap();
        if n < 29 {
            assert!(r.is_none(), "frame complete after sub-packet {n}");
        } else {
            let counts = r.expect("frame complete after sub-packet 29");
            for (ch, row) in counts.iter().enumerate() {
                for (bin, &c) in row.iter().enumerate() {
                    assert_eq!(
                        c,
                        ((ch as u32) << 16) | ((bin as u32) << 8) | (bin ^ ch) as u32
                    );
                }
            }
        }
    }
    done(d);
}

#[test]
fn result_interrupt_is_cleared_and_a_non_subpacket_page_refused() {
    let mut d = driver(&[
        T::write_read(A, vec![0xE1], vec![0x02]),
        T::write(A, vec![0xE1, 0x02]),
        T::write_read(A, vec![0xE1], vec![0x08]),
        T::write(A, vec![0xE1, 0x08]),
        T::write_read(A, vec![0x20], {
            let mut p = subpacket(0, |_| 0);
            p[0] = 0x10;
            p
        }),
    ]);
    assert_eq!(d.poll(), Ok(None));
    assert_eq!(d.poll(), Err(Tmf882xError::NotASubpacket { header: 0x10 }));
    done(d);
}

#[test]
fn a_repeated_subpacket_drops_the_partial_frame() {
    let mut expect = Vec::new();
    for n in [0u8, 1, 1] {
        expect.push(T::write_read(A, vec![0xE1], vec![0x08]));
        expect.push(T::write(A, vec![0xE1, 0x08]));
        expect.push(T::write_read(A, vec![0x20], subpacket(n, |_| 1)));
    }
    let mut d = driver(&expect);
    assert_eq!(d.poll(), Ok(None));
    assert_eq!(d.poll(), Ok(None));
    assert_eq!(
        d.poll(),
        Err(Tmf882xError::Assemble(AssembleError::Repeated(1)))
    );
    done(d);
}

#[test]
fn stop_sends_the_stop_command() {
    let mut d = driver(&[
        T::write(A, vec![0x08, 0xFF]),
        T::write_read(A, vec![0x08], vec![0x00]),
    ]);
    d.stop_measurement().unwrap();
    done(d);
}
