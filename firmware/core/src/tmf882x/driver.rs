//! The TMF882x driver: the register sequences of the ams host driver, on any `embedded-hal` 1.0
//! I2C bus and delay. Every wait is bounded (a few polls 1 ms apart), so a missing or hung sensor
//! gives an error, never a hang.

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;
use tprf_protocol::BINS;

use super::assembler::{AssembleError, HistogramAssembler};
use super::registers as reg;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tmf882xError<E> {
    /// The bus reported an error (NAK: no sensor at the address, or a bus fault).
    I2c(E),
    /// ENABLE never showed CPU ready after power-on.
    CpuNotReady,
    /// The sensor runs the bootloader and no application image was given.
    NoImage,
    /// A bootloader command did not report OK (the status byte read back).
    Bootloader { command: u8, status: u8 },
    /// After the download and RAM remap the APPID register did not show the measurement app.
    AppNotStarted { appid: u8 },
    /// An application command did not reach the expected status.
    Command { command: u8, status: u8 },
    /// After loading the common config page, CONFIG_RESULT did not hold its id.
    ConfigPage { found: u8 },
    /// A histogram interrupt, but the page read is not a sub-packet (bit 7 of its first byte).
    NotASubpacket { header: u8 },
    /// A sub-packet out of order (see [`HistogramAssembler`]).
    Assemble(AssembleError),
}

/// What the driver configures before a measurement (common config page fields).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tmf882xConfig {
    /// Measurement period in milliseconds.
    pub period_ms: u16,
    /// Iterations per measurement, in units of 1024.
    pub kilo_iterations: u16,
    /// SPAD map id (1 = 3x3 zones, normal field of view).
    pub spad_map: u8,
}

/// Polls of a status register, 1 ms apart, before giving up (the ams driver waits 1-25 ms).
const STATUS_POLLS: u32 = 30;

pub struct Tmf882x<I2C, D> {
    i2c: I2C,
    delay: D,
    address: u8,
    assembler: HistogramAssembler,
}

impl<I2C: I2c, D: DelayNs> Tmf882x<I2C, D> {
    pub fn new(i2c: I2C, delay: D, address: u8) -> Self {
        Tmf882x {
            i2c,
            delay,
            address,
            assembler: HistogramAssembler::new(),
        }
    }

    /// The bus, for a simulation's inspection of the device behind it.
    pub fn bus_mut(&mut self) -> &mut I2C {
        &mut self.i2c
    }

    /// Gives the bus back (tests check the mock's expectations through it).
    pub fn release(self) -> (I2C, D) {
        (self.i2c, self.delay)
    }

    fn read(&mut self, register: u8, buf: &mut [u8]) -> Result<(), Tmf882xError<I2C::Error>> {
        self.i2c
            .write_read(self.address, &[register], buf)
            .map_err(Tmf882xError::I2c)
    }

    fn read_u8(&mut self, register: u8) -> Result<u8, Tmf882xError<I2C::Error>> {
        let mut b = [0u8];
        self.read(register, &mut b)?;
        Ok(b[0])
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), Tmf882xError<I2C::Error>> {
        self.i2c
            .write(self.address, bytes)
            .map_err(Tmf882xError::I2c)
    }

    /// Polls `register` until its first byte is `expected` (reading `len` bytes each time, as the
    /// bootloader's 3-byte status wants); returns the last byte read on timeout.
    fn wait_for(&mut self, register: u8, expected: u8, len: usize) -> Result<(), u8> {
        let mut buf = [0u8; 4];
        let mut last = !expected;
        for i in 0..STATUS_POLLS {
            if i > 0 {
                self.delay.delay_ms(1);
            }
            if self.read(register, &mut buf[..len]).is_ok() {
                last = buf[0];
                if last == expected {
                    return Ok(());
                }
            }
        }
        Err(last)
    }

    /// Powers the sensor on (PON) and waits for its CPU. The enable pin must already be high.
    pub fn power_on(&mut self) -> Result<(), Tmf882xError<I2C::Error>> {
        let enable = self.read_u8(reg::ENABLE)?;
        if enable & reg::ENABLE_CPU_READY == 0 {
            // Keep the other bits (the ams driver keeps its remap bits the same way).
            self.write(&[reg::ENABLE, enable | reg::ENABLE_PON])?;
        }
        // The ams driver reads ENABLE once more than needed after PON: the first read after
        // power-up may be stale.
        let _ = self.read_u8(reg::ENABLE)?;
        for i in 0..STATUS_POLLS {
            if i > 0 {
                self.delay.delay_ms(1);
            }
            if self.read_u8(reg::ENABLE)? & reg::ENABLE_CPU_READY != 0 {
                return Ok(());
            }
        }
        Err(Tmf882xError::CpuNotReady)
    }

    /// The running application: [`reg::APPID_BOOTLOADER`] or [`reg::APPID_MEASUREMENT`].
    pub fn app_id(&mut self) -> Result<u8, Tmf882xError<I2C::Error>> {
        self.read_u8(reg::APPID)
    }

    /// Brings up the measurement application: nothing to do if it already runs; from the
    /// bootloader, downloads `image` to RAM at `load_address` and starts it.
    pub fn start_application(
        &mut self,
        image: Option<&[u8]>,
        load_address: u16,
    ) -> Result<(), Tmf882xError<I2C::Error>> {
        match self.app_id()? {
            reg::APPID_MEASUREMENT => Ok(()),
            _ => self.download(image.ok_or(Tmf882xError::NoImage)?, load_address),
        }
    }

    /// One bootloader command: `cmd, len, data.., checksum` to CMD_STAT, where the checksum is the
    /// byte sum of everything before it, inverted; then waits for the OK status.
    fn bootloader(&mut self, cmd: u8, data: &[u8]) -> Result<(), Tmf882xError<I2C::Error>> {
        let mut frame = [0u8; 3 + reg::BL_MAX_CHUNK + 1];
        frame[0] = reg::CMD_STAT;
        frame[1] = cmd;
        frame[2] = data.len() as u8;
        frame[3..3 + data.len()].copy_from_slice(data);
        let sum = frame[1..3 + data.len()]
            .iter()
            .fold(0u8, |s, b| s.wrapping_add(*b));
        frame[3 + data.len()] = !sum;
        self.write(&frame[..4 + data.len()])?;
        if cmd == reg::BL_RAMREMAP_RESET {
            // The bootloader does not answer a successful remap: the application's id does.
            return Ok(());
        }
        self.wait_for(reg::CMD_STAT, reg::BL_CMD_OK, 3)
            .map_err(|status| Tmf882xError::Bootloader {
                command: cmd,
                status,
            })
    }

    /// Downloads an application image through the bootloader and starts it.
    pub fn download(
        &mut self,
        image: &[u8],
        load_address: u16,
    ) -> Result<(), Tmf882xError<I2C::Error>> {
        self.bootloader(reg::BL_ADDR_RAM, &load_address.to_le_bytes())?;
        for chunk in image.chunks(reg::BL_MAX_CHUNK) {
            self.bootloader(reg::BL_W_RAM, chunk)?;
        }
        self.bootloader(reg::BL_RAMREMAP_RESET, &[])?;
        // The ams driver waits 10 ms for the application to publish its version.
        self.delay.delay_ms(10);
        self.wait_for(reg::APPID, reg::APPID_MEASUREMENT, 4)
            .map_err(|appid| Tmf882xError::AppNotStarted { appid })
    }

    fn command(&mut self, cmd: u8, expect: u8) -> Result<(), Tmf882xError<I2C::Error>> {
        self.write(&[reg::CMD_STAT, cmd])?;
        self.wait_for(reg::CMD_STAT, expect, 1)
            .map_err(|status| Tmf882xError::Command {
                command: cmd,
                status,
            })
    }

    /// Loads the common config page, sets period, iterations, SPAD map and raw histogram
    /// dumping, and writes the page back.
    pub fn configure(&mut self, config: &Tmf882xConfig) -> Result<(), Tmf882xError<I2C::Error>> {
        self.command(reg::CMD_LOAD_CONFIG_PAGE_COMMON, reg::STAT_OK)?;
        let page = self.read_u8(reg::CONFIG_RESULT)?;
        if page != reg::CMD_LOAD_CONFIG_PAGE_COMMON {
            return Err(Tmf882xError::ConfigPage { found: page });
        }
        let p = config.period_ms.to_le_bytes();
        let k = config.kilo_iterations.to_le_bytes();
        self.write(&[reg::PERIOD_MS_LSB, p[0], p[1], k[0], k[1]])?;
        self.write(&[reg::SPAD_MAP_ID, config.spad_map])?;
        self.write(&[reg::HIST_DUMP, reg::HIST_DUMP_RAW])?;
        self.command(reg::CMD_WRITE_CONFIG_PAGE, reg::STAT_OK)
    }

    /// Clears pending interrupts, enables the result and raw histogram interrupts and starts
    /// measuring.
    pub fn start_measurement(&mut self) -> Result<(), Tmf882xError<I2C::Error>> {
        self.assembler.reset();
        self.write(&[reg::INT_STATUS, 0xFF])?;
        let enabled = self.read_u8(reg::INT_ENAB)?;
        self.write(&[
            reg::INT_ENAB,
            enabled | reg::INT_RESULT | reg::INT_RAW_HISTOGRAM,
        ])?;
        self.command(reg::CMD_MEASURE, reg::STAT_ACCEPTED)
    }

    pub fn stop_measurement(&mut self) -> Result<(), Tmf882xError<I2C::Error>> {
        self.assembler.reset();
        self.command(reg::CMD_STOP, reg::STAT_OK)
    }

    /// Services the sensor once: reads and clears the interrupt bits; on a raw histogram
    /// interrupt reads the sub-packet and adds it to the frame in progress. Returns the frame's
    /// counts when that sub-packet completed it. (Result pages are cleared but not read: the
    /// bridge streams histograms.)
    pub fn poll(
        &mut self,
    ) -> Result<Option<&[[u32; BINS]; tprf_protocol::CHANNELS]>, Tmf882xError<I2C::Error>> {
        let status = self.read_u8(reg::INT_STATUS)? & (reg::INT_RESULT | reg::INT_RAW_HISTOGRAM);
        if status == 0 {
            return Ok(None);
        }
        self.write(&[reg::INT_STATUS, status])?;
        if status & reg::INT_RAW_HISTOGRAM == 0 {
            return Ok(None);
        }
        let mut page = [0u8; reg::SUBPACKET_LEN];
        self.read(reg::CONFIG_RESULT, &mut page)?;
        if page[0] & reg::SUBPACKET_HEADER_FLAG == 0 {
            return Err(Tmf882xError::NotASubpacket { header: page[0] });
        }
        let number = page[reg::SUBPACKET_NUMBER_OFFSET];
        let mut payload = [0u8; BINS];
        payload.copy_from_slice(
            &page[reg::SUBPACKET_PAYLOAD_OFFSET..reg::SUBPACKET_PAYLOAD_OFFSET + BINS],
        );
        self.assembler
            .push(number, &payload)
            .map_err(Tmf882xError::Assemble)
    }
}
