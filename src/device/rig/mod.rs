//! tprf's own rig (the pulser and sensor-bridge firmware in `firmware/`), driven over a serial
//! port through the framed protocol crate the firmware itself is built with (`tprf-protocol`):
//! requests and their replies matched by tag ([`RigLink`]), and the unsolicited histogram
//! frames, refused frames and stray replies that arrive between them ([`Incoming`]); and the
//! rig as the light source of a scope capture ([`RigPulser`]).

mod link;
mod pulser;

pub use link::{DEFAULT_REPLY_TIMEOUT, Incoming, RigError, RigLink};
pub use pulser::{PulserError, PulserSettings, RigPulser};
pub use tprf_protocol::{
    ErrorCode, HistogramFrame, Identity, PulseConfig, Request, Response, Status, TriggerConfig,
    TriggerMode,
};

/// The `--dialect` name of the rig's protocol.
pub const DIALECT: &str = "tprf-rig";
/// The baud rate to open the port at when the resource gives none (a USB CDC-ACM port ignores
/// it; a serial bridge to a board's UART would not).
pub const DEFAULT_BAUD: u32 = 1_000_000;
