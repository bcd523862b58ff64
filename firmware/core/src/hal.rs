//! What the core needs of the board: a pulse output that runs a burst by itself (PIO on the
//! RP2040) and stops at once when told, and an interlock input.

use tprf_protocol::{PulseConfig, TriggerConfig};

/// One burst as the core hands it to the hardware, already checked against the safety limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Burst {
    pub pulse: PulseConfig,
    pub trigger: TriggerConfig,
    /// Delay from the start of the burst to the first laser pulse (the trigger lead when a
    /// trigger precedes it, else 0).
    pub first_pulse_offset_ns: u32,
}

/// The laser pulse output.
pub trait PulseOutput {
    /// Starts `burst` now (`now` is for simulations; hardware ignores it). The hardware stops by
    /// itself after `burst.pulse.count` pulses.
    fn start(&mut self, burst: &Burst, now: crate::Instant);
    /// Stops at once: output low, remaining pulses cancelled. Safe to call when idle.
    fn stop(&mut self, now: crate::Instant);
    /// Whether a burst may start now as far as the hardware's own clock is concerned. The core
    /// keeps the rate and duty limits between bursts on its estimate of when each pulse happened;
    /// a board whose real pulses lag that estimate (by the CPU time between reading the clock and
    /// starting the output) enforces the same hold-off on the pulses it really made here. Fire
    /// is refused as `Busy` while this is false.
    fn ready(&mut self) -> bool {
        true
    }
    /// A new trigger configuration was accepted: a board sets the trigger output's idle level
    /// (its polarity) now rather than at the next burst. Never touches the laser output.
    fn trigger_configured(&mut self, _trigger: &TriggerConfig) {}
}

/// The safety interlock (door switch, key switch, beam shutter): firing is allowed only while it
/// reads closed. A disconnected input must read open (pull-down on a normally-open loop).
pub trait Interlock {
    fn is_closed(&mut self) -> bool;
}
