//! One SCPI oscilloscope driver for every dialect: [`ScpiScope`] forwards each setting to its
//! dialect's command builders and runs the shared steps (identify, send, query the scale), so
//! the forwarding is written once; a [`ScpiDialect`] says only what differs between vendors.
//!
//! Every command builder is a required item of the trait, with no default: a dialect that does
//! not say how it applies a setting does not compile, so none can drop one silently.

use super::limits::limits;
use super::{
    ChannelSetup, Dialect, InstrumentError, Oscilloscope, Preamble, ScopeError, ScopeSettings,
    Timebase, Trigger, identify_over, query_number, query_positive, send_all,
};
use crate::device::scpi::ScpiError;
use crate::device::scpi::{Identity, ScpiPort};
use crate::device::transport::Transport;
use std::time::Duration;

/// What one vendor's SCPI dialect sends and how it reads back; the commands are pure
/// functions (settings in, command lines out), tested without a device.
pub trait ScpiDialect: Send {
    const DIALECT: Dialect;

    /// Channel on, its scale and its offset.
    fn channel_commands(channel: u8, setup: &ChannelSetup) -> Vec<String>;
    fn timebase_commands(timebase: &Timebase) -> Vec<String>;
    fn trigger_commands(trigger: &Trigger) -> Vec<String>;
    /// Average `count` acquisitions; 1 turns averaging off.
    fn averaging_commands(count: u32) -> Vec<String>;
    /// Arm one acquisition.
    fn single_commands() -> Vec<String>;
    /// The query whose reply is `channel`'s scale in volts per division.
    fn scale_query(channel: u8) -> String;
    /// The queries that read back each setting the driver sends.
    fn readback_queries(channel: u8, trigger_channel: u8) -> ReadbackQueries;

    /// Block until the armed acquisition is complete, or fail after `timeout`.
    fn wait_for_trigger<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        timeout: Duration,
    ) -> Result<(), ScopeError>;

    fn read_preamble<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        channel: u8,
    ) -> Result<Preamble, ScopeError>;

    /// The sample bytes of the record `preamble` describes, in the vendor's chunks.
    fn read_data<T: Transport>(
        &mut self,
        port: &mut ScpiPort<T>,
        channel: u8,
        preamble: &Preamble,
    ) -> Result<Vec<u8>, ScopeError>;
}

/// The queries whose replies are the settings as an instrument applied them: each reply's
/// last word is the number (a header or a unit suffix around it is allowed, as
/// [`query_number`] reads it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadbackQueries {
    pub volts_per_div: String,
    pub offset_v: String,
    pub seconds_per_div: String,
    pub delay_s: String,
    pub trigger_level_v: String,
    /// Asked only when averaging is on; the reply's last number is the count.
    pub averages: String,
}

/// The error queue query. SCPI-99's `:SYSTem:ERRor?`, which the DS1000Z and InfiniiVision
/// programming guides list; that the SDS1000X-E and MSO4/5/6 answer it too was not confirmed
/// in the references searched (December 2026: the mocks of both do).
pub const ERROR_QUERY: &str = ":SYSTem:ERRor?";

/// More entries than any of these instruments' queues holds (30 on InfiniiVision): a queue
/// that never says "No error" is a fault, not an endless list.
const MOST_ERRORS: usize = 64;

/// A scope speaking dialect `D` behind any transport.
pub struct ScpiScope<D, T> {
    port: ScpiPort<T>,
    dialect: D,
}

impl<D: ScpiDialect + Default, T: Transport> ScpiScope<D, T> {
    pub fn new(transport: T) -> Self {
        ScpiScope {
            port: ScpiPort::new(transport),
            dialect: D::default(),
        }
    }
}

impl<D, T> ScpiScope<D, T> {
    pub fn port(&self) -> &ScpiPort<T> {
        &self.port
    }

    pub fn port_mut(&mut self) -> &mut ScpiPort<T> {
        &mut self.port
    }
}

impl<D: ScpiDialect, T: Transport> Oscilloscope for ScpiScope<D, T> {
    fn dialect(&self) -> Dialect {
        D::DIALECT
    }
    fn describe(&self) -> String {
        self.port.describe()
    }
    fn identify(&mut self) -> Result<Identity, ScopeError> {
        identify_over(&mut self.port)
    }
    fn check_limits(&self, settings: &ScopeSettings) -> Result<(), ScopeError> {
        limits(D::DIALECT).check(settings)
    }
    fn read_back(&mut self, requested: &ScopeSettings) -> Result<ScopeSettings, ScopeError> {
        let q = D::readback_queries(requested.channel, requested.trigger.channel);
        let port = &mut self.port;
        let mut applied = *requested;
        applied.vertical.volts_per_div = query_positive(port, &q.volts_per_div)?;
        applied.vertical.offset_v = query_number(port, &q.offset_v)?;
        applied.timebase.seconds_per_div = query_positive(port, &q.seconds_per_div)?;
        applied.timebase.delay_s = query_number(port, &q.delay_s)?;
        applied.trigger.level_v = query_number(port, &q.trigger_level_v)?;
        if requested.averages > 1 {
            let count = query_number(port, &q.averages)?;
            if !(1.0..=1e9).contains(&count) || count.fract() != 0.0 {
                return Err(ScpiError::BadReply {
                    device: port.describe(),
                    command: q.averages.clone(),
                    reply: count.to_string(),
                    expected: "a whole average count".to_string(),
                }
                .into());
            }
            applied.averages = count as u32;
        }
        Ok(applied)
    }
    fn drain_errors(&mut self) -> Result<Vec<InstrumentError>, ScopeError> {
        let mut errors = Vec::new();
        for _ in 0..MOST_ERRORS {
            let reply = self.port.query(ERROR_QUERY)?;
            match InstrumentError::parse(&reply) {
                Ok(None) => return Ok(errors),
                Ok(Some(e)) => errors.push(e),
                Err(problem) => {
                    return Err(ScpiError::BadReply {
                        device: self.port.describe(),
                        command: ERROR_QUERY.to_string(),
                        reply: crate::device::scpi::preview(reply.as_bytes()),
                        expected: format!("code,\"text\" ({problem})"),
                    }
                    .into());
                }
            }
        }
        Err(ScpiError::BadReply {
            device: self.port.describe(),
            command: ERROR_QUERY.to_string(),
            reply: format!("{} errors and still no \"No error\"", errors.len()),
            expected: format!("at most {MOST_ERRORS} errors, then 0,\"No error\""),
        }
        .into())
    }
    fn set_channel(&mut self, channel: u8, setup: &ChannelSetup) -> Result<(), ScopeError> {
        send_all(&mut self.port, &D::channel_commands(channel, setup))
    }
    fn read_volts_per_div(&mut self, channel: u8) -> Result<f64, ScopeError> {
        query_positive(&mut self.port, &D::scale_query(channel))
    }
    fn set_timebase(&mut self, timebase: &Timebase) -> Result<(), ScopeError> {
        send_all(&mut self.port, &D::timebase_commands(timebase))
    }
    fn set_trigger(&mut self, trigger: &Trigger) -> Result<(), ScopeError> {
        send_all(&mut self.port, &D::trigger_commands(trigger))
    }
    fn set_averaging(&mut self, count: u32) -> Result<(), ScopeError> {
        send_all(&mut self.port, &D::averaging_commands(count))
    }
    fn single(&mut self) -> Result<(), ScopeError> {
        send_all(&mut self.port, &D::single_commands())
    }
    fn sync(&mut self) -> Result<(), ScopeError> {
        // *STB? (IEEE 488.2, every dialect has it) reads the status byte and changes nothing;
        // *OPC? would wait for the armed acquisition itself on some scopes.
        self.port.query("*STB?")?;
        Ok(())
    }
    fn wait_for_trigger(&mut self, timeout: Duration) -> Result<(), ScopeError> {
        self.dialect.wait_for_trigger(&mut self.port, timeout)
    }
    fn read_preamble(&mut self, channel: u8) -> Result<Preamble, ScopeError> {
        self.dialect.read_preamble(&mut self.port, channel)
    }
    fn read_raw(&mut self, channel: u8) -> Result<(Preamble, Vec<u8>), ScopeError> {
        let preamble = self.dialect.read_preamble(&mut self.port, channel)?;
        let raw = self.dialect.read_data(&mut self.port, channel, &preamble)?;
        Ok((preamble, raw))
    }
}
