//! The rig as the light source of a scope capture (`tprf capture --rig`): set its pulse and
//! trigger output, arm it, fire one burst per shot, and read back the firmware's own account of
//! each burst. The firmware enforces the safety limits; this side only reports its refusals,
//! and disarms the rig when the capture ends, however it ends.

use super::link::{DEFAULT_REPLY_TIMEOUT, RigError, RigLink};
use crate::capture::{FireRecord, PulseRecord, PulserLimits, PulserRecord, TriggerRecord};
use crate::device::transport::Transport;
use std::time::{Duration, Instant};
use tprf_protocol::{BoardKind, ErrorCode, Identity, PulseConfig, TriggerConfig, TriggerMode};

/// How long a Fire keeps being retried while the previous burst runs or the firmware's
/// rate hold-off lasts (its refusals `Busy` and `RateTooHigh` between bursts).
const HOLD_OFF_RETRY: Duration = Duration::from_secs(2);

/// What the capture asks of the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PulserSettings {
    pub pulse: PulseConfig,
    pub trigger: TriggerConfig,
    /// The scope channel the trigger output is wired to (recorded, not sent).
    pub trigger_channel: u8,
}

/// An armed rig, one burst per [`fire`](Self::fire). Dropping it disarms the rig.
pub struct RigPulser<T: Transport> {
    link: RigLink<T>,
    record: PulserRecord,
    armed: bool,
}

fn board_name(board: BoardKind) -> &'static str {
    match board {
        BoardKind::Simulated => "simulated",
        BoardKind::Rp2040Pico => "rp2040-pico",
    }
}

fn mode_name(mode: TriggerMode) -> &'static str {
    match mode {
        TriggerMode::Off => "off",
        TriggerMode::EveryPulse => "every-pulse",
        TriggerMode::FirstPulse => "first-pulse",
    }
}

/// The record of a rig set to `settings`.
fn pulser_record(resource: &str, id: &Identity, settings: &PulserSettings) -> PulserRecord {
    let [major, minor, patch] = id.firmware_version;
    let l = id.limits;
    PulserRecord {
        resource: resource.to_string(),
        board: board_name(id.board).to_string(),
        firmware_version: format!("{major}.{minor}.{patch}"),
        serial: id.serial,
        protocol_version: id.protocol_version,
        limits: PulserLimits {
            max_duty_ppm: l.max_duty_ppm,
            max_rate_hz: l.max_rate_hz,
            min_width_ns: l.min_width_ns,
            max_width_ns: l.max_width_ns,
            max_count: l.max_count,
            heartbeat_timeout_ms: l.heartbeat_timeout_ms,
        },
        pulse: PulseRecord {
            width_ns: settings.pulse.width_ns,
            period_ns: settings.pulse.period_ns,
            count: settings.pulse.count,
        },
        trigger: TriggerRecord {
            mode: mode_name(settings.trigger.mode).to_string(),
            lead_ns: settings.trigger.lead_ns,
            width_ns: settings.trigger.width_ns,
            active_high: settings.trigger.active_high,
        },
        trigger_channel: settings.trigger_channel,
    }
}

/// Failures of a pulsed capture's rig, with what the firmware said.
#[derive(Debug, thiserror::Error)]
pub enum PulserError {
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error("{port}: the rig has no pulser (Identify says capabilities 0x{capabilities:02x})")]
    NoPulser { port: String, capabilities: u8 },
    #[error("{port}: a pulsed capture needs the trigger output on (every-pulse or first-pulse)")]
    TriggerOff { port: String },
    #[error(
        "{port}: the rig disarmed itself ({why}) and refuses to fire; {action}",
        why = code.describe()
    )]
    Disarmed {
        port: String,
        code: ErrorCode,
        action: &'static str,
    },
}

impl<T: Transport> RigPulser<T> {
    /// Identify the rig, set its trigger and pulse (the firmware refuses anything beyond its
    /// limits, named in the error), and arm it.
    pub fn open(port: T, settings: &PulserSettings) -> Result<RigPulser<T>, PulserError> {
        let mut link = RigLink::new(port);
        let resource = link.describe().to_string();
        let id = link.identify()?;
        if !id.capabilities.pulser() {
            return Err(PulserError::NoPulser {
                port: resource,
                capabilities: id.capabilities.0,
            });
        }
        if settings.trigger.mode == TriggerMode::Off {
            return Err(PulserError::TriggerOff { port: resource });
        }
        // From a known state: whatever an earlier session left running stops here.
        link.disarm()?;
        link.stop_stream()?;
        link.set_trigger(settings.trigger)?;
        link.set_pulse(settings.pulse)?;
        link.arm()?;
        Ok(RigPulser {
            record: pulser_record(&resource, &id, settings),
            link,
            armed: true,
        })
    }

    /// The rig as the capture records it.
    pub fn record(&self) -> &PulserRecord {
        &self.record
    }

    /// Fire one burst. The previous burst's hold-off (the firmware's rate and duty limits) is
    /// waited out; a rig the watchdog disarmed is re-armed once (said in the shot's record);
    /// one the interlock disarmed is not, and the capture ends with the firmware's reason.
    pub fn fire(&mut self) -> Result<bool, PulserError> {
        // The firmware's status says why it is no longer armed (its last fault, before any
        // refusal of ours replaces it).
        let status = self.link.status()?;
        let mut rearmed = false;
        if !status.armed {
            let port = self.link.describe().to_string();
            match status.last_error {
                Some(ErrorCode::WatchdogExpired) if status.interlock_closed => {
                    self.link.arm()?;
                    rearmed = true;
                }
                code => {
                    self.armed = false;
                    return Err(PulserError::Disarmed {
                        port,
                        code: code.unwrap_or(ErrorCode::NotArmed),
                        action: if status.interlock_closed {
                            "check the rig and capture again"
                        } else {
                            "close the interlock and capture again"
                        },
                    });
                }
            }
        }
        let started = Instant::now();
        loop {
            match self.link.fire() {
                Ok(()) => return Ok(rearmed),
                Err(e) => match e.code() {
                    Some(
                        ErrorCode::Busy | ErrorCode::RateTooHigh | ErrorCode::DutyCycleTooHigh,
                    ) if started.elapsed() < HOLD_OFF_RETRY => {
                        std::thread::sleep(Duration::from_millis(1));
                    }
                    _ => return Err(e.into()),
                },
            }
        }
    }

    /// The firmware's account after a shot's trigger: its uptime and the pulses it booked.
    pub fn account(&mut self, rearmed: bool) -> Result<FireRecord, PulserError> {
        let status = self.link.status()?;
        Ok(FireRecord {
            uptime_ms: status.uptime_ms,
            pulses_fired: status.pulses_fired,
            rearmed,
        })
    }

    /// Disarm the rig (also done on drop; this one reports a failure).
    pub fn disarm(&mut self) -> Result<(), PulserError> {
        if self.armed {
            self.armed = false;
            self.link.disarm()?;
        }
        Ok(())
    }
}

impl<T: Transport> Drop for RigPulser<T> {
    fn drop(&mut self) {
        if self.armed {
            // Best effort: a rig that no longer answers disarms itself by its watchdog.
            let _ = self
                .link
                .request(tprf_protocol::Request::Disarm, DEFAULT_REPLY_TIMEOUT);
        }
    }
}
