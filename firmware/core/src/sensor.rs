//! The histogram sensor as the command handler sees it, implemented for the TMF882x driver and
//! for boards without a sensor.

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;
use tprf_protocol::{BINS, CHANNELS};

use crate::tmf882x::{Tmf882x, Tmf882xConfig, Tmf882xError};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorFault {
    /// The sensor answered wrongly or not at all (bus error, command status, timeout).
    Bus,
    /// A frame was lost inside the sensor link (sub-packet out of order): count it as dropped.
    FrameLost,
}

pub trait Sensor {
    /// Whether this board has a sensor at all.
    fn present(&self) -> bool;
    /// Configures and starts measuring with histogram output.
    fn start(&mut self, spad_map: u8, period_ms: u16) -> Result<(), SensorFault>;
    fn stop(&mut self);
    /// Services the sensor; a frame's counts when one completed.
    fn poll(&mut self) -> Result<Option<&[[u32; BINS]; CHANNELS]>, SensorFault>;
}

/// A board without a sensor (a pulser only).
pub struct NoSensor;

impl Sensor for NoSensor {
    fn present(&self) -> bool {
        false
    }

    fn start(&mut self, _: u8, _: u16) -> Result<(), SensorFault> {
        Err(SensorFault::Bus)
    }

    fn stop(&mut self) {}

    fn poll(&mut self) -> Result<Option<&[[u32; BINS]; CHANNELS]>, SensorFault> {
        Ok(None)
    }
}

/// A sensor that may be missing: a board finds out at power-up whether its TMF882x answered and
/// its application runs, and reports `None` as "no sensor" (Identify, and StartStream refused).
impl<S: Sensor> Sensor for Option<S> {
    fn present(&self) -> bool {
        self.as_ref().is_some_and(|s| s.present())
    }

    fn start(&mut self, spad_map: u8, period_ms: u16) -> Result<(), SensorFault> {
        match self {
            Some(s) => s.start(spad_map, period_ms),
            None => Err(SensorFault::Bus),
        }
    }

    fn stop(&mut self) {
        if let Some(s) = self {
            s.stop();
        }
    }

    fn poll(&mut self) -> Result<Option<&[[u32; BINS]; CHANNELS]>, SensorFault> {
        match self {
            Some(s) => s.poll(),
            None => Ok(None),
        }
    }
}

/// Iterations per measurement, in units of 1024: the smallest the ams sample configurations
/// use, with their shortest period (33 ms).
pub const KILO_ITERATIONS: u16 = 537;

fn fault<E>(e: Tmf882xError<E>) -> SensorFault {
    match e {
        Tmf882xError::Assemble(_) => SensorFault::FrameLost,
        _ => SensorFault::Bus,
    }
}

impl<I2C: I2c, D: DelayNs> Sensor for Tmf882x<I2C, D> {
    fn present(&self) -> bool {
        true
    }

    fn start(&mut self, spad_map: u8, period_ms: u16) -> Result<(), SensorFault> {
        let config = Tmf882xConfig {
            period_ms,
            kilo_iterations: KILO_ITERATIONS,
            spad_map,
        };
        self.configure(&config).map_err(fault)?;
        self.start_measurement().map_err(fault)
    }

    fn stop(&mut self) {
        // A stop that fails leaves the sensor measuring; the next start reconfigures it anyway.
        let _ = self.stop_measurement();
    }

    fn poll(&mut self) -> Result<Option<&[[u32; BINS]; CHANNELS]>, SensorFault> {
        Tmf882x::poll(self).map_err(fault)
    }
}
