//! `tprf capture --rig R`: tprf's rig (firmware/) fires the light of every shot and triggers the
//! scope, and the bundle records the rig and each shot's burst beside the waveforms. Here: the
//! rig's options, opening it (the in-process mock rig wired to the mock scope's trigger input),
//! and one fired shot.

use super::exit::{FailAs, Failure};
use anyhow::{Context, Result, anyhow};
use clap::Args;
use std::time::Duration;
use tprf::capture::FireRecord;
use tprf::device::resource::{Resource, SerialSettings};
use tprf::device::rig::{
    DEFAULT_BAUD, PulseConfig, PulserSettings, RigPulser, TriggerConfig, TriggerMode,
};
use tprf::device::scope::Oscilloscope;
use tprf::device::transport::Transport;
use tprf::mock::trigger_line::TriggerLine;

/// The rig that lights each shot, as the capture opened it.
pub(super) type ShotPulser = RigPulser<Box<dyn Transport>>;

#[derive(Args)]
pub struct PulsedArgs {
    /// Fire each shot's light with tprf's rig (firmware/) and trigger the scope from its trigger
    /// output: ASRL/dev/ttyACM0::INSTR, a TCP serial bridge, or mock::tprf-rig (in process, its
    /// trigger output wired to a mock:: scope's trigger input). The rig's pulse, limits and each
    /// shot's burst go into capture.json.
    #[arg(long)]
    pub(super) rig: Option<String>,
    /// --rig: laser pulse width, ns (the firmware allows 8 to 1000 unless its limits say less).
    #[arg(long, default_value_t = 10)]
    pulse_width_ns: u32,
    /// --rig: time between the pulses of a burst, ns.
    #[arg(long, default_value_t = 100_000)]
    pulse_period_ns: u32,
    /// --rig: laser pulses per shot (a scope averaging N acquisitions needs N).
    #[arg(long, default_value_t = 1)]
    pulses: u32,
    /// --rig: how long the trigger edge precedes each laser pulse, ns.
    #[arg(long, default_value_t = 100)]
    trigger_lead_ns: u32,
    /// --rig: the trigger output pulse's width, ns.
    #[arg(long, default_value_t = 50)]
    trigger_width_ns: u32,
    /// --rig: a trigger edge before every laser pulse, or only before a burst's first.
    #[arg(long, default_value = "every-pulse", value_parser = ["every-pulse", "first-pulse"])]
    trigger_mode: String,
    /// --rig, mock::tprf-rig only: a fault on the simulated board, e.g. interlock-open:3 (the
    /// interlock opens after the third burst).
    #[arg(long = "rig-fault", requires = "rig")]
    rig_faults: Vec<String>,
}

/// The trigger level a rig's trigger output is read at: half the RP2040's 3.3 V logic high.
pub(super) const RIG_TRIGGER_LEVEL_V: f64 = 1.65;

impl PulsedArgs {
    fn settings(&self, trigger_channel: u8) -> PulserSettings {
        PulserSettings {
            pulse: PulseConfig {
                width_ns: self.pulse_width_ns,
                period_ns: self.pulse_period_ns,
                count: self.pulses,
            },
            trigger: TriggerConfig {
                mode: if self.trigger_mode == "first-pulse" {
                    TriggerMode::FirstPulse
                } else {
                    TriggerMode::EveryPulse
                },
                lead_ns: self.trigger_lead_ns,
                width_ns: self.trigger_width_ns,
                active_high: true,
            },
            trigger_channel,
        }
    }

    /// Open and arm the rig for a capture from `scope_device`; a mock rig comes with the wire
    /// its trigger output drives, for the mock scope's options.
    pub(super) fn open(
        &self,
        scope_device: &str,
        trigger_channel: u8,
    ) -> Result<Option<(ShotPulser, Option<TriggerLine>)>> {
        let Some(rig) = &self.rig else {
            return Ok(None);
        };
        let scope_is_mock = scope_device.starts_with("mock::");
        let (port, line): (Box<dyn Transport>, Option<TriggerLine>) =
            match tprf::device::resource::parse(rig) {
                Err(e) => return Err(anyhow!("--rig {rig}: {e}")).fail_as(Failure::Input),
                Ok(Resource::Mock { name }) if name == tprf::mock::rig::MOCK_RIG_NAME => {
                    if !scope_is_mock {
                        return Err(anyhow!(
                            "--rig {rig}: the mock rig fires no real light; pair it with a \
                             mock:: scope (its trigger input is wired to the mock rig)"
                        ))
                        .fail_as(Failure::Input);
                    }
                    let line = TriggerLine::new();
                    (self.mock_rig(line.clone())?, Some(line))
                }
                Ok(_) if !self.rig_faults.is_empty() => {
                    return Err(anyhow!("--rig-fault is for --rig mock::tprf-rig"))
                        .fail_as(Failure::Input);
                }
                Ok(_) if scope_is_mock => {
                    return Err(anyhow!(
                        "--rig {rig}: a mock:: scope sees the scene, not this rig's light; use \
                         --rig mock::tprf-rig, or a real scope"
                    ))
                    .fail_as(Failure::Input);
                }
                Ok(Resource::Serial { port, settings }) => (
                    open_port(&Resource::Serial {
                        port,
                        settings: Some(settings.unwrap_or(SerialSettings {
                            baud: DEFAULT_BAUD,
                            ..SerialSettings::default()
                        })),
                    })?,
                    None,
                ),
                Ok(tcp @ Resource::Tcp { .. }) => (open_port(&tcp)?, None),
                Ok(other) => {
                    return Err(anyhow!(
                        "--rig {other}: tprf's rig is reached on a serial port \
                         (ASRL/dev/ttyACM0::INSTR), a TCP socket to a serial bridge, or in \
                         process as mock::{}",
                        tprf::mock::rig::MOCK_RIG_NAME
                    ))
                    .fail_as(Failure::Input);
                }
            };
        let pulser = RigPulser::open(port, &self.settings(trigger_channel)).map_err(|e| {
            // The firmware refusing a pulse beyond its limits is the user's to change.
            let refused =
                matches!(&e, tprf::device::rig::PulserError::Rig(r) if r.code().is_some());
            super::exit::mark(
                anyhow!("setting up the rig: {e}"),
                if refused {
                    Failure::Input
                } else {
                    Failure::Device
                },
            )
        })?;
        Ok(Some((pulser, line)))
    }

    /// The in-process mock rig without a sensor (a pulser board), its trigger on `line`.
    fn mock_rig(&self, line: TriggerLine) -> Result<Box<dyn Transport>> {
        use tprf::mock::rig::{InProcessRig, MOCK_RIG_NAME};
        use tprf::mock::rig_faults::{RigFault, RigFaults};
        let faults = self
            .rig_faults
            .iter()
            .map(|f| RigFault::parse(f))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| anyhow!("--rig-fault: {e}"))
            .fail_as(Failure::Input)?;
        let rig = InProcessRig::start_pulser(RigFaults::new(faults), line);
        Ok(Box::new(
            tprf::device::transport::memory::MemoryTransport::new(
                rig,
                format!("mock::{MOCK_RIG_NAME}"),
            ),
        ))
    }
}

fn open_port(resource: &Resource) -> Result<Box<dyn Transport>> {
    tprf::device::transport::open::open(resource, Duration::from_millis(100))
        .map_err(|e| anyhow!("--rig {resource}: {e}"))
        .fail_as(Failure::Device)
}

/// One shot lit by the rig: the scope armed first (and its arming confirmed), then the burst, then the trigger awaited
/// and the firmware's account read, then the record.
pub(super) fn fired_shot(
    scope: &mut dyn Oscilloscope,
    pulser: &mut ShotPulser,
    channel: u8,
    trigger_timeout: Duration,
) -> Result<(tprf::device::scope::Waveform, FireRecord)> {
    scope.single().context("arming the scope")?;
    // The scope has armed before the rig fires: over a socket the single-shot command could
    // still be in flight, and the pulse would come before the scope could see it.
    scope.sync().context("waiting for the scope to arm")?;
    let rearmed = pulser.fire().context("firing the rig")?;
    scope
        .wait_for_trigger(trigger_timeout)
        .context("waiting for the rig's trigger")?;
    let fire = pulser
        .account(rearmed)
        .context("reading the rig's status")?;
    let waveform = scope.read_waveform(channel)?;
    Ok((waveform, fire))
}
