//! The in-process mock rig: the real firmware core, its real TMF882x driver against the
//! simulated sensor, the simulated pulser and interlock, all on one simulated clock. A caller
//! writes protocol bytes in, advances time, and reads protocol bytes out, as it would over a
//! serial port.

use tprf_firmware_core::tmf882x::{Tmf882x, registers};
use tprf_firmware_core::{BoardInfo, DEFAULT_LIMITS, Firmware};
use tprf_protocol::BoardKind;

use crate::clock::{SimClock, SimDelay};
use crate::pulser::{SimInterlock, SimPulser};
use crate::tmf882x::{HistogramSource, SimTmf882x};

/// The sensor as the rig's firmware owns it: the real driver on the simulated bus, or none.
pub type RigSensor<H> = Option<Tmf882x<SimTmf882x<H>, SimDelay>>;

/// Histogram frames the rig's queue holds (as on the Pico).
pub const RIG_QUEUE_FRAMES: usize = 4;

pub const RIG_INFO: BoardInfo = BoardInfo {
    board: BoardKind::Simulated,
    firmware_version: [0, 1, 0],
    serial: 0x7E57,
    limits: DEFAULT_LIMITS,
    sensor_id: 0,
};

/// I2C clock of the simulated bus, as on the Pico board.
pub const RIG_I2C_HZ: u32 = 400_000;

pub struct MockRig<H> {
    pub clock: SimClock,
    pub pulser: SimPulser,
    pub interlock: SimInterlock,
    pub firmware: Firmware<SimPulser, SimInterlock, RigSensor<H>, RIG_QUEUE_FRAMES>,
    /// How many bytes per call the simulated USB link accepts (`usize::MAX`: all).
    pub link_bytes_per_step: usize,
}

impl<H: HistogramSource> MockRig<H> {
    /// Powers up like the Pico board does: the driver powers the sensor on and, if it sits in
    /// its bootloader, downloads `image` (at `load_address`). `sensor: None` is a pulser-only
    /// rig; a sensor that cannot be brought up leaves the rig without one, as on the board.
    pub fn new(sensor: Option<(H, bool)>, image: Option<&[u8]>, load_address: u16) -> Self {
        let clock = SimClock::default();
        let sensor = sensor.and_then(|(source, app_running)| {
            let bus = SimTmf882x::new(
                clock.clone(),
                registers::I2C_ADDRESS,
                RIG_I2C_HZ,
                app_running,
                source,
            );
            let mut driver = Tmf882x::new(bus, SimDelay(clock.clone()), registers::I2C_ADDRESS);
            driver.power_on().ok()?;
            driver.start_application(image, load_address).ok()?;
            Some(driver)
        });
        let pulser = SimPulser::default();
        let interlock = SimInterlock::default();
        let firmware = Firmware::new(RIG_INFO, pulser.clone(), interlock.clone(), sensor);
        MockRig {
            clock,
            pulser,
            interlock,
            firmware,
            link_bytes_per_step: usize::MAX,
        }
    }

    /// Bytes from the host.
    pub fn write(&mut self, bytes: &[u8]) {
        self.firmware.receive(bytes, self.clock.now());
    }

    /// One pass of the board's main loop after `dt_ns` of simulated time: poll (which may spend
    /// bus time on the sensor), then hand the link what it takes. Returns the bytes sent.
    pub fn step(&mut self, dt_ns: u64) -> Vec<u8> {
        self.clock.advance(dt_ns);
        self.firmware.poll(self.clock.now());
        let mut out = Vec::new();
        let mut left = self.link_bytes_per_step;
        self.firmware.transmit(&mut |b: &[u8]| {
            let n = b.len().min(left);
            out.extend_from_slice(&b[..n]);
            left -= n;
            n
        });
        out
    }

    /// The simulated sensor (through the driver), if the rig has one.
    pub fn sensor(&mut self) -> Option<&mut Tmf882x<SimTmf882x<H>, SimDelay>> {
        self.firmware.sensor_mut().as_mut()
    }
}
