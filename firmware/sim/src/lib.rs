//! The firmware core running on the host against a simulated board, for tests and for the host's
//! mock rig: one simulated clock, a TMF882x simulated behind the `embedded-hal` I2C traits (so the
//! real driver runs against it), a pulser that records its bursts, an interlock, and [`MockRig`],
//! which wires them to the real [`tprf_firmware_core::Firmware`] and speaks the protocol in bytes.

pub mod clock;
pub mod pulser;
pub mod rig;
pub mod tmf882x;

pub use clock::{SimClock, SimDelay};
pub use pulser::{EmittedPulse, SimInterlock, SimPulser};
pub use rig::{MockRig, RigSensor};
pub use tmf882x::{HistogramSource, SimTmf882x, SyntheticPeak};
