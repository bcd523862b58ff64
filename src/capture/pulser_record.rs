//! What a scope capture records of the rig that fired its light (`tprf capture --rig`): the
//! board that answered, its safety limits, the pulse and trigger it was set to, and per shot
//! the firmware's own account of the burst that lit it.

use serde::{Deserialize, Serialize};

/// The rig of a pulsed capture, as its firmware identified itself and was configured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PulserRecord {
    /// The rig's port, as the user named it.
    pub resource: String,
    /// `simulated` or `rp2040-pico`.
    pub board: String,
    /// `MAJOR.MINOR.PATCH`.
    pub firmware_version: String,
    pub serial: u64,
    pub protocol_version: u8,
    /// The limits the firmware enforces whatever the host asks.
    pub limits: PulserLimits,
    /// The burst each shot fires, as the firmware accepted it.
    pub pulse: PulseRecord,
    pub trigger: TriggerRecord,
    /// The scope channel the rig's trigger output is wired to.
    pub trigger_channel: u8,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PulserLimits {
    pub max_duty_ppm: u32,
    pub max_rate_hz: u32,
    pub min_width_ns: u32,
    pub max_width_ns: u32,
    pub max_count: u32,
    pub heartbeat_timeout_ms: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PulseRecord {
    pub width_ns: u32,
    pub period_ns: u32,
    /// Pulses per burst (per shot).
    pub count: u32,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TriggerRecord {
    /// `every-pulse` or `first-pulse`.
    pub mode: String,
    /// How long the trigger edge precedes the laser pulse.
    pub lead_ns: u32,
    pub width_ns: u32,
    pub active_high: bool,
}

/// The burst that lit one shot, as the firmware reported it after the scope triggered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FireRecord {
    /// The firmware's uptime when its status was read after the shot's trigger, ms.
    pub uptime_ms: u64,
    /// Laser pulses the firmware has booked since power-up, this shot's included once its
    /// burst has ended (a burst still running when the status was read counts at the next).
    pub pulses_fired: u64,
    /// The firmware's watchdog had disarmed the pulser (the host was silent for longer than
    /// its heartbeat timeout, e.g. reading a long record) and the capture re-armed it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub rearmed: bool,
}
