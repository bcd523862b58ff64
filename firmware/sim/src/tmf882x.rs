//! A TMF882x simulated behind the `embedded-hal` 1.0 I2C traits, at the register level the real
//! driver uses: ENABLE power-on, the bootloader (address, RAM writes with their checksum, remap),
//! the common config page, measure / stop, write-1-to-clear interrupts and the raw histogram
//! sub-packets read from CONFIG_RESULT. Histograms come from a [`HistogramSource`].
//!
//! Where the sensor's behaviour is not documented in the sources firmware/README.md lists, the
//! simulation picks one and says so: measurement k starts at `start + k * period` and publishes
//! its 30 sub-packets one at a time, the next when the previous page was read; a measurement that
//! starts while sub-packets of the previous one are unread replaces them; config page commands
//! are refused while measuring. Bus time is charged to
//! the clock at the configured I2C rate (9 bits per byte, plus start, stop and address).

use embedded_hal::i2c::{ErrorKind, ErrorType, I2c, NoAcknowledgeSource, Operation};
use tprf_firmware_core::tmf882x::registers as reg;
use tprf_protocol::{BINS, CHANNELS};

use crate::clock::SimClock;

/// Where a simulated sensor's histograms come from: `out[channel][bin]` for measurement `k`
/// (24-bit counts; higher bits are cut as the sensor's would be).
pub trait HistogramSource {
    fn histogram(&mut self, k: u32, out: &mut [[u32; BINS]; CHANNELS]);
}

/// A stand-in scene: a reference peak in channel 0 at bin 20, and in each zone a peak whose bin
/// moves with the zone and the measurement number, on a floor. Every count differs from the
/// next measurement's, so a frame mixed from two measurements is detectable.
pub struct SyntheticPeak;

impl HistogramSource for SyntheticPeak {
    fn histogram(&mut self, k: u32, out: &mut [[u32; BINS]; CHANNELS]) {
        for (ch, row) in out.iter_mut().enumerate() {
            let peak = if ch == 0 {
                20
            } else {
                30 + 5 * ch as u32 + k % 7
            };
            for (bin, c) in row.iter_mut().enumerate() {
                let d = (bin as i64 - peak as i64).unsigned_abs() as u32;
                let signal = if d < 4 { 200_000 >> (2 * d) } else { 0 };
                *c = 100 + 3 * ch as u32 + k * 11 + signal;
            }
        }
    }
}

/// Registers of the common config page the simulation keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ConfigPage {
    pub period_ms: u16,
    pub kilo_iterations: u16,
    pub spad_map: u8,
    pub hist_dump: u8,
}

pub struct SimTmf882x<H> {
    clock: SimClock,
    address: u8,
    i2c_hz: u64,
    regs: [u8; 256],
    pointer: u8,
    app_running: bool,
    ram_address: u16,
    /// Bytes written through the bootloader, as (address, data) chunks.
    pub downloaded: Vec<(u16, Vec<u8>)>,
    pub config: ConfigPage,
    measuring: Option<Measuring>,
    source: H,
    counts: [[u32; BINS]; CHANNELS],
    /// Measurements started, and those replaced before all their sub-packets were read.
    pub measurements: u32,
    pub measurements_overrun: u32,
}

#[derive(Debug, Clone, Copy)]
struct Measuring {
    next_start: u64,
    period_ns: u64,
    /// The sub-packet now published in the page (None: none pending).
    published: Option<u8>,
}

impl<H: HistogramSource> SimTmf882x<H> {
    /// A sensor at `address` that starts in the bootloader (`app_running` false, as after power-up)
    /// or already runs its measurement application.
    pub fn new(clock: SimClock, address: u8, i2c_hz: u32, app_running: bool, source: H) -> Self {
        let mut s = SimTmf882x {
            clock,
            address,
            i2c_hz: i2c_hz as u64,
            regs: [0; 256],
            pointer: 0,
            app_running,
            ram_address: 0,
            downloaded: Vec::new(),
            config: ConfigPage {
                period_ms: 33,
                kilo_iterations: 537,
                spad_map: 1,
                hist_dump: 0,
            },
            measuring: None,
            source,
            counts: [[0; BINS]; CHANNELS],
            measurements: 0,
            measurements_overrun: 0,
        };
        s.regs[reg::APPID as usize] = if app_running {
            reg::APPID_MEASUREMENT
        } else {
            reg::APPID_BOOTLOADER
        };
        s
    }

    pub fn is_measuring(&self) -> bool {
        self.measuring.is_some()
    }

    fn charge_bus(&self, bytes: usize) {
        // Start, address byte, stop: about 20 bit times; 9 per data byte.
        let bits = 20 + 9 * bytes as u64;
        self.clock.advance(bits * 1_000_000_000 / self.i2c_hz);
    }

    /// Starts measurements that are due, and publishes the first sub-packet of the newest.
    fn update(&mut self) {
        let now = self.clock.now();
        let Some(mut m) = self.measuring else { return };
        if now < m.next_start {
            return;
        }
        // Only the newest due measurement is kept; one still being read is replaced.
        let due = (now - m.next_start) / m.period_ns + 1;
        if m.published.is_some() {
            self.measurements_overrun += 1;
        }
        self.measurements_overrun += (due - 1) as u32;
        self.measurements += due as u32;
        m.next_start += due * m.period_ns;
        let k = self.measurements - 1;
        self.source.histogram(k, &mut self.counts);
        m.published = Some(0);
        self.measuring = Some(m);
        self.publish(0);
    }

    fn publish(&mut self, n: u8) {
        let base = reg::CONFIG_RESULT as usize;
        let (channel, shift) = (n as usize % CHANNELS, 8 * (n as usize / CHANNELS));
        self.regs[base] = reg::SUBPACKET_HEADER_FLAG | reg::HIST_DUMP_RAW;
        self.regs[base + 1..base + 4].fill(0);
        self.regs[base + reg::SUBPACKET_NUMBER_OFFSET] = n;
        self.regs[base + reg::SUBPACKET_NUMBER_OFFSET + 1] = BINS as u8;
        self.regs[base + reg::SUBPACKET_NUMBER_OFFSET + 2] = 0;
        for (i, &c) in self.counts[channel].iter().enumerate() {
            self.regs[base + reg::SUBPACKET_PAYLOAD_OFFSET + i] = (c >> shift) as u8;
        }
        self.regs[reg::INT_STATUS as usize] |= reg::INT_RAW_HISTOGRAM;
        if n as usize == 3 * CHANNELS - 1 {
            self.regs[reg::INT_STATUS as usize] |= reg::INT_RESULT;
        }
    }

    /// A page read finished: publish the next sub-packet of the measurement, if any.
    fn page_read(&mut self) {
        if let Some(mut m) = self.measuring {
            if let Some(n) = m.published {
                let next = n + 1;
                m.published = ((next as usize) < 3 * CHANNELS).then_some(next);
                self.measuring = Some(m);
                if let Some(next) = m.published {
                    self.publish(next);
                }
            }
        }
    }

    fn set_status(&mut self, bytes: &[u8]) {
        let at = reg::CMD_STAT as usize;
        self.regs[at..at + bytes.len()].copy_from_slice(bytes);
    }

    fn bootloader_command(&mut self, frame: &[u8]) {
        // cmd, len, data.., checksum = !(sum of cmd, len, data).
        let ok = frame.len() >= 3 && frame.len() == 3 + frame[1] as usize && {
            let sum = frame[..frame.len() - 1]
                .iter()
                .fold(0u8, |s, b| s.wrapping_add(*b));
            !sum == frame[frame.len() - 1]
        };
        if !ok {
            // A checksum or size error: any status other than 0 is an error to the driver.
            self.set_status(&[0x02, 0x00, 0xFD]);
            return;
        }
        let data = &frame[2..frame.len() - 1];
        match frame[0] {
            reg::BL_ADDR_RAM if data.len() == 2 => {
                self.ram_address = u16::from_le_bytes([data[0], data[1]]);
                self.set_status(&[0x00, 0x00, 0xFF]);
            }
            reg::BL_W_RAM => {
                self.downloaded.push((self.ram_address, data.to_vec()));
                self.ram_address = self.ram_address.wrapping_add(data.len() as u16);
                self.set_status(&[0x00, 0x00, 0xFF]);
            }
            reg::BL_RAMREMAP_RESET if !self.downloaded.is_empty() => {
                self.app_running = true;
                self.regs[reg::APPID as usize..reg::APPID as usize + 4].copy_from_slice(&[
                    reg::APPID_MEASUREMENT,
                    4,
                    0,
                    0,
                ]);
            }
            _ => self.set_status(&[0x01, 0x00, 0xFE]),
        }
    }

    fn app_command(&mut self, cmd: u8) {
        let base = reg::CONFIG_RESULT as usize;
        // The simulation's choice: config pages are refused while a measurement runs (the ams
        // driver always stops before configuring).
        let config_cmd = matches!(
            cmd,
            reg::CMD_LOAD_CONFIG_PAGE_COMMON | reg::CMD_WRITE_CONFIG_PAGE
        );
        if config_cmd && self.measuring.is_some() {
            self.set_status(&[0x02]);
            return;
        }
        match cmd {
            reg::CMD_LOAD_CONFIG_PAGE_COMMON => {
                self.regs[base] = reg::CMD_LOAD_CONFIG_PAGE_COMMON;
                let p = self.config.period_ms.to_le_bytes();
                let k = self.config.kilo_iterations.to_le_bytes();
                self.regs[reg::PERIOD_MS_LSB as usize..reg::PERIOD_MS_LSB as usize + 4]
                    .copy_from_slice(&[p[0], p[1], k[0], k[1]]);
                self.regs[reg::SPAD_MAP_ID as usize] = self.config.spad_map;
                self.regs[reg::HIST_DUMP as usize] = self.config.hist_dump;
                self.set_status(&[reg::STAT_OK]);
            }
            reg::CMD_WRITE_CONFIG_PAGE => {
                let r = |a: u8| self.regs[a as usize];
                self.config = ConfigPage {
                    period_ms: u16::from_le_bytes([
                        r(reg::PERIOD_MS_LSB),
                        r(reg::PERIOD_MS_LSB + 1),
                    ]),
                    kilo_iterations: u16::from_le_bytes([
                        r(reg::PERIOD_MS_LSB + 2),
                        r(reg::PERIOD_MS_LSB + 3),
                    ]),
                    spad_map: r(reg::SPAD_MAP_ID),
                    hist_dump: r(reg::HIST_DUMP),
                };
                self.set_status(&[reg::STAT_OK]);
            }
            reg::CMD_MEASURE => {
                let period_ns = self.config.period_ms.max(1) as u64 * 1_000_000;
                self.measuring =
                    (self.config.hist_dump == reg::HIST_DUMP_RAW).then_some(Measuring {
                        next_start: self.clock.now() + period_ns,
                        period_ns,
                        published: None,
                    });
                self.set_status(&[reg::STAT_ACCEPTED]);
            }
            reg::CMD_STOP => {
                self.measuring = None;
                self.set_status(&[reg::STAT_OK]);
            }
            _ => self.set_status(&[0x02]),
        }
    }

    fn write(&mut self, bytes: &[u8]) {
        let Some((&first, rest)) = bytes.split_first() else {
            return;
        };
        self.pointer = first;
        if rest.is_empty() {
            return;
        }
        match first {
            reg::CMD_STAT if !self.app_running => self.bootloader_command(rest),
            reg::CMD_STAT => self.app_command(rest[0]),
            reg::ENABLE => {
                let v = rest[0];
                // PON: the CPU is ready at once in the simulation.
                self.regs[reg::ENABLE as usize] = if v & reg::ENABLE_PON != 0 {
                    v | reg::ENABLE_CPU_READY
                } else {
                    v & !reg::ENABLE_CPU_READY
                };
            }
            reg::INT_STATUS => self.regs[reg::INT_STATUS as usize] &= !rest[0],
            _ => {
                for (i, &b) in rest.iter().enumerate() {
                    self.regs[first.wrapping_add(i as u8) as usize] = b;
                }
            }
        }
    }

    fn read(&mut self, buf: &mut [u8]) {
        for (i, b) in buf.iter_mut().enumerate() {
            *b = self.regs[self.pointer.wrapping_add(i as u8) as usize];
        }
        if self.pointer == reg::CONFIG_RESULT && buf.len() >= reg::SUBPACKET_LEN {
            self.page_read();
        }
    }
}

impl<H> ErrorType for SimTmf882x<H> {
    type Error = ErrorKind;
}

impl<H: HistogramSource> I2c for SimTmf882x<H> {
    fn transaction(
        &mut self,
        address: u8,
        operations: &mut [Operation<'_>],
    ) -> Result<(), ErrorKind> {
        if address != self.address {
            self.charge_bus(0);
            return Err(ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address));
        }
        self.update();
        for op in operations {
            match op {
                Operation::Write(bytes) => {
                    self.charge_bus(bytes.len());
                    self.write(bytes);
                }
                Operation::Read(buf) => {
                    self.charge_bus(buf.len());
                    self.read(buf);
                }
            }
        }
        Ok(())
    }
}
