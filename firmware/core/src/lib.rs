//! Board-independent firmware logic for tprf's pulser and sensor bridge: the command handler and
//! its state machine, laser safety, the pulse sequencer, the watchdog, histogram buffering and the
//! TMF882x driver. No I/O of its own: the board crate (or a simulation) supplies the hardware
//! through the traits in [`hal`] and calls [`Firmware`] from its main loop.
#![no_std]

pub mod firmware;
pub mod hal;
pub mod outbox;
pub mod pulse_timing;
pub mod queue;
pub mod safety;
pub mod sensor;
pub mod sequencer;
pub mod tmf882x;
pub mod watchdog;

pub use firmware::{BoardInfo, Firmware};
pub use hal::{Burst, Interlock, PulseOutput};
pub use safety::DEFAULT_LIMITS;
pub use sensor::{NoSensor, Sensor, SensorFault};

/// Nanoseconds since the firmware started: the one clock every module takes (a 1 MHz board
/// timer times 1000, or a simulated clock in tests).
pub type Instant = u64;
