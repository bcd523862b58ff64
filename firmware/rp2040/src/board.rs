//! The Pico board: its pin map, its safety limits and what it says of itself in Identify.

use tprf_firmware_core::{BoardInfo, DEFAULT_LIMITS};
use tprf_protocol::{BoardKind, SafetyLimits};

use crate::pulser::CYCLES;

/// Laser driver input (PIO0 SM0 side-set). Pico pin 4.
pub const LASER_PIN: u8 = 2;
/// Scope trigger output (PIO0 SM1 side-set). Pico pin 5.
pub const TRIGGER_PIN: u8 = 3;
/// TMF882x SDA / SCL (I2C0). Pico pins 6 and 7.
pub const SDA_PIN: u8 = 4;
pub const SCL_PIN: u8 = 5;
/// Interlock loop input, pulled down: 3V3 through the closed loop reads closed. Pico pin 9.
pub const INTERLOCK_PIN: u8 = 6;
/// TMF882x EN (enable) output. Pico pin 10.
pub const SENSOR_ENABLE_PIN: u8 = 7;
/// On-board LED: lit while armed.
pub const LED_PIN: u8 = 25;

/// The Pico's crystal.
pub const XTAL_HZ: u32 = 12_000_000;
/// TMF882x I2C clock (the sensor supports fast-mode plus; 400 kHz leaves margin on jumper wires).
pub const I2C_HZ: u32 = 400_000;

/// The core's default limits, with the shortest pulse the PIO program can make (2 cycles of
/// 8 ns); widths are made in 8 ns steps, rounded down.
pub const LIMITS: SafetyLimits = SafetyLimits {
    min_width_ns: CYCLES.min_high_ns(),
    ..DEFAULT_LIMITS
};

pub const INFO: BoardInfo = BoardInfo {
    board: BoardKind::Rp2040Pico,
    firmware_version: [0, 1, 0],
    // Not read from the flash's unique id yet (firmware/README.md, "Known gaps").
    serial: 0,
    limits: LIMITS,
    sensor_id: 0,
};

/// Frames the histogram queue holds while the USB link is behind (5.2 KB each).
pub const QUEUE_FRAMES: usize = 4;

/// The RP2040's own watchdog: a main loop stuck this long resets the chip, which comes up with
/// every output low and disarmed.
pub const HARDWARE_WATCHDOG_MS: u32 = 500;
