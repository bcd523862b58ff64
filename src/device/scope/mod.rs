//! Oscilloscopes: the one [`Oscilloscope`] interface every driver implements, the settings it
//! takes, and one driver per vendor dialect (Rigol DS1000Z, Siglent SDS X-E, Keysight
//! InfiniiVision, Tektronix), each generic over its transport.
//!
//! Each driver file keeps its commands as pure functions (settings in, command text out) and its
//! preamble parser pure (reply text in, [`Preamble`] out), so both are tested without a device;
//! the driver itself is [`ScpiScope`] over the file's [`ScpiDialect`], which forwards every
//! setting to those functions in one place.

mod fields;
pub mod instrument_error;
pub mod keysight;
pub mod limits;
mod poll;
pub mod rigol;
mod scpi_scope;
pub mod siglent;
pub mod tektronix;
pub mod wavedesc;
mod waveform;

pub use fields::PreambleError;
pub use instrument_error::InstrumentError;
pub use scpi_scope::{ERROR_QUERY, ReadbackQueries, ScpiDialect, ScpiScope};
pub use waveform::{
    MAX_POINTS, Preamble, SIGLENT_CODES_PER_DIV, SampleEncoding, VoltsFormula, Waveform,
    decode_volts, decode_volts_into,
};

use crate::device::scpi::{Identity, IdentityError, ScpiError};
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// The command dialects the drivers speak.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Dialect {
    Rigol,
    Siglent,
    Keysight,
    Tektronix,
}

impl Dialect {
    pub const ALL: [Dialect; 4] = [
        Dialect::Rigol,
        Dialect::Siglent,
        Dialect::Keysight,
        Dialect::Tektronix,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Dialect::Rigol => "rigol",
            Dialect::Siglent => "siglent",
            Dialect::Keysight => "keysight",
            Dialect::Tektronix => "tektronix",
        }
    }

    pub fn from_name(name: &str) -> Option<Dialect> {
        Dialect::ALL
            .into_iter()
            .find(|d| d.name().eq_ignore_ascii_case(name))
    }

    /// The TCP port of the instrument's raw SCPI socket as it ships: the DS1000Z listens on
    /// 5555, the SDS X-E and InfiniiVision on 5025 (the port Keysight standardised its SCPI
    /// sockets on), the MSO4/5/6 on 4000. The Keysight figure is from Keysight's manuals; the
    /// others are the figures users report (issue 14), not confirmed in a programming guide
    /// among the references searched (December 2026).
    pub fn raw_socket_port(self) -> u16 {
        match self {
            Dialect::Rigol => 5555,
            Dialect::Siglent | Dialect::Keysight => 5025,
            Dialect::Tektronix => 4000,
        }
    }

    /// The dialect of a scope from its `*IDN?` manufacturer field.
    pub fn from_identity(identity: &Identity) -> Option<Dialect> {
        let maker = identity.manufacturer.to_ascii_uppercase();
        if maker.contains("RIGOL") {
            Some(Dialect::Rigol)
        } else if maker.contains("SIGLENT") {
            Some(Dialect::Siglent)
        } else if maker.contains("KEYSIGHT") || maker.contains("AGILENT") {
            Some(Dialect::Keysight)
        } else if maker.contains("TEKTRONIX") {
            Some(Dialect::Tektronix)
        } else {
            None
        }
    }
}

impl std::fmt::Display for Dialect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Slope {
    Rising,
    Falling,
}

/// Vertical settings of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChannelSetup {
    pub volts_per_div: f64,
    pub offset_v: f64,
}

/// Horizontal settings: scale, and where the trigger sits (delay of the screen centre).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timebase {
    pub seconds_per_div: f64,
    pub delay_s: f64,
}

/// An edge trigger.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Trigger {
    pub channel: u8,
    pub level_v: f64,
    pub slope: Slope,
}

/// Every setting a capture applies, recorded in the capture bundle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScopeSettings {
    pub channel: u8,
    pub vertical: ChannelSetup,
    pub timebase: Timebase,
    pub trigger: Trigger,
    /// Acquisitions averaged per shot; 1 means no averaging.
    pub averages: u32,
}

impl ScopeSettings {
    /// Settings for a nanosecond-scale time-of-flight pulse on `channel`.
    pub fn time_of_flight(channel: u8, averages: u32) -> ScopeSettings {
        ScopeSettings {
            channel,
            vertical: ChannelSetup {
                volts_per_div: 0.05,
                offset_v: 0.0,
            },
            timebase: Timebase {
                seconds_per_div: 5e-9,
                delay_s: 20e-9,
            },
            trigger: Trigger {
                channel,
                level_v: 0.0,
                slope: Slope::Rising,
            },
            averages,
        }
    }

    /// Refuse settings no scope accepts, before anything is sent.
    pub fn validate(&self) -> Result<(), ScopeError> {
        let bad = |what: String| Err(ScopeError::BadSetting(what));
        if !(1..=8).contains(&self.channel) || !(1..=8).contains(&self.trigger.channel) {
            return bad(format!(
                "channel {} / trigger channel {}: channels are numbered 1 to 8",
                self.channel, self.trigger.channel
            ));
        }
        if !(self.vertical.volts_per_div.is_finite() && self.vertical.volts_per_div > 0.0) {
            return bad(format!(
                "volts per division {} must be positive",
                self.vertical.volts_per_div
            ));
        }
        if !(self.timebase.seconds_per_div.is_finite() && self.timebase.seconds_per_div > 0.0) {
            return bad(format!(
                "seconds per division {} must be positive",
                self.timebase.seconds_per_div
            ));
        }
        for (name, v) in [
            ("offset_v", self.vertical.offset_v),
            ("delay_s", self.timebase.delay_s),
            ("level_v", self.trigger.level_v),
        ] {
            if !v.is_finite() {
                return bad(format!("{name} {v} must be a finite number"));
            }
        }
        if !(1..=65536).contains(&self.averages) {
            return bad(format!(
                "averages {} must be between 1 and 65536",
                self.averages
            ));
        }
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ScopeError {
    #[error(transparent)]
    Scpi(#[from] ScpiError),
    #[error("{device}: {source}")]
    Identity {
        device: String,
        source: IdentityError,
    },
    #[error("{device}: the {dialect} preamble is not usable: {source}")]
    Preamble {
        device: String,
        dialect: Dialect,
        source: PreambleError,
    },
    #[error(
        "{device}: no trigger within {waited:?}; is the pulser running and the trigger level right?"
    )]
    TriggerTimeout { device: String, waited: Duration },
    #[error("{device}: the scope reported status {status:?} while waiting for the trigger")]
    AcquisitionFailed { device: String, status: String },
    #[error("bad setting: {0}")]
    BadSetting(String),
    #[error("{device}: all {shots} recorded shots have been served")]
    ReplayExhausted { device: String, shots: usize },
    #[error("{device}: the waveform has {got} bytes, the preamble announced {expected}")]
    WaveformLength {
        device: String,
        expected: usize,
        got: usize,
    },
}

/// The one interface to an oscilloscope, whatever its vendor or its connection.
pub trait Oscilloscope: Send {
    fn dialect(&self) -> Dialect;

    /// The connection, as the user would name it.
    fn describe(&self) -> String;

    fn identify(&mut self) -> Result<Identity, ScopeError>;

    fn set_channel(&mut self, channel: u8, setup: &ChannelSetup) -> Result<(), ScopeError>;

    /// The vertical scale `channel` is at now (what the front panel, an autoscale or an
    /// earlier session left), volts per division.
    fn read_volts_per_div(&mut self, channel: u8) -> Result<f64, ScopeError>;

    fn set_timebase(&mut self, timebase: &Timebase) -> Result<(), ScopeError>;

    fn set_trigger(&mut self, trigger: &Trigger) -> Result<(), ScopeError>;

    /// Average `count` acquisitions per record; 1 turns averaging off.
    fn set_averaging(&mut self, count: u32) -> Result<(), ScopeError>;

    /// Arm a single acquisition.
    fn single(&mut self) -> Result<(), ScopeError>;

    /// Return once the instrument has carried out every command sent so far (a query's reply
    /// proves it: an instrument answers in order). A capture whose light is fired by the host
    /// calls it between [`single`](Self::single) and the fire, so the pulse cannot come before
    /// the scope is armed.
    fn sync(&mut self) -> Result<(), ScopeError>;

    /// Block until the armed acquisition is complete, or fail after `timeout`.
    fn wait_for_trigger(&mut self, timeout: Duration) -> Result<(), ScopeError>;

    fn read_preamble(&mut self, channel: u8) -> Result<Preamble, ScopeError>;

    /// Read the last acquisition of `channel` in the vendor's chunks: its preamble and the
    /// sample bytes exactly as sent, not yet decoded.
    fn read_raw(&mut self, channel: u8) -> Result<(Preamble, Vec<u8>), ScopeError>;

    /// Read the last acquisition of `channel`, decoded with the vendor's formula, raw bytes kept.
    fn read_waveform(&mut self, channel: u8) -> Result<Waveform, ScopeError> {
        let (preamble, raw) = self.read_raw(channel)?;
        let got = raw.len();
        Waveform::from_raw(channel, &preamble, raw).map_err(|_| ScopeError::WaveformLength {
            device: self.describe(),
            expected: preamble.points * preamble.encoding.bytes_per_sample(),
            got,
        })
    }

    /// Refuse settings this instrument cannot take, naming its limit, before anything is
    /// sent (a replayed or simulated-in-process scope has no limits of its own: it accepts).
    fn check_limits(&self, settings: &ScopeSettings) -> Result<(), ScopeError> {
        let _ = settings;
        Ok(())
    }

    /// The settings as the instrument applied them (scopes round a scale to their own steps),
    /// read back after [`configure`](Self::configure) sent `requested`. A scope that cannot
    /// be asked (a replay) returns `requested`.
    fn read_back(&mut self, requested: &ScopeSettings) -> Result<ScopeSettings, ScopeError> {
        Ok(*requested)
    }

    /// Read the instrument's error queue until it says "No error", oldest first.
    fn drain_errors(&mut self) -> Result<Vec<InstrumentError>, ScopeError> {
        Ok(Vec::new())
    }

    /// Apply every setting in `settings`, in the order scopes expect, after checking them
    /// against the instrument's limits.
    fn configure(&mut self, settings: &ScopeSettings) -> Result<(), ScopeError> {
        settings.validate()?;
        self.check_limits(settings)?;
        self.set_channel(settings.channel, &settings.vertical)?;
        self.set_timebase(&settings.timebase)?;
        self.set_trigger(&settings.trigger)?;
        self.set_averaging(settings.averages)
    }

    /// One shot: arm, wait, read.
    fn acquire(&mut self, channel: u8, timeout: Duration) -> Result<Waveform, ScopeError> {
        self.single()?;
        self.wait_for_trigger(timeout)?;
        self.read_waveform(channel)
    }
}

impl<S: Oscilloscope + ?Sized> Oscilloscope for Box<S> {
    fn dialect(&self) -> Dialect {
        (**self).dialect()
    }
    fn describe(&self) -> String {
        (**self).describe()
    }
    fn identify(&mut self) -> Result<Identity, ScopeError> {
        (**self).identify()
    }
    fn set_channel(&mut self, channel: u8, setup: &ChannelSetup) -> Result<(), ScopeError> {
        (**self).set_channel(channel, setup)
    }
    fn read_volts_per_div(&mut self, channel: u8) -> Result<f64, ScopeError> {
        (**self).read_volts_per_div(channel)
    }
    fn check_limits(&self, settings: &ScopeSettings) -> Result<(), ScopeError> {
        (**self).check_limits(settings)
    }
    fn read_back(&mut self, requested: &ScopeSettings) -> Result<ScopeSettings, ScopeError> {
        (**self).read_back(requested)
    }
    fn drain_errors(&mut self) -> Result<Vec<InstrumentError>, ScopeError> {
        (**self).drain_errors()
    }
    fn configure(&mut self, settings: &ScopeSettings) -> Result<(), ScopeError> {
        (**self).configure(settings)
    }
    fn set_timebase(&mut self, timebase: &Timebase) -> Result<(), ScopeError> {
        (**self).set_timebase(timebase)
    }
    fn set_trigger(&mut self, trigger: &Trigger) -> Result<(), ScopeError> {
        (**self).set_trigger(trigger)
    }
    fn set_averaging(&mut self, count: u32) -> Result<(), ScopeError> {
        (**self).set_averaging(count)
    }
    fn single(&mut self) -> Result<(), ScopeError> {
        (**self).single()
    }
    fn sync(&mut self) -> Result<(), ScopeError> {
        (**self).sync()
    }
    fn wait_for_trigger(&mut self, timeout: Duration) -> Result<(), ScopeError> {
        (**self).wait_for_trigger(timeout)
    }
    fn read_preamble(&mut self, channel: u8) -> Result<Preamble, ScopeError> {
        (**self).read_preamble(channel)
    }
    fn read_raw(&mut self, channel: u8) -> Result<(Preamble, Vec<u8>), ScopeError> {
        (**self).read_raw(channel)
    }
    fn read_waveform(&mut self, channel: u8) -> Result<Waveform, ScopeError> {
        (**self).read_waveform(channel)
    }
}

/// Query `*IDN?` and parse it; shared by every SCPI driver.
pub(crate) fn identify_over<T: crate::device::transport::Transport>(
    port: &mut crate::device::scpi::ScpiPort<T>,
) -> Result<Identity, ScopeError> {
    let reply = port.query("*IDN?")?;
    Identity::parse(&reply).map_err(|source| ScopeError::Identity {
        device: port.describe(),
        source,
    })
}

/// A preamble `port`'s instrument sent that `dialect`'s parser refused.
pub(crate) fn preamble_error<T: crate::device::transport::Transport>(
    port: &crate::device::scpi::ScpiPort<T>,
    dialect: Dialect,
    source: PreambleError,
) -> ScopeError {
    ScopeError::Preamble {
        device: port.describe(),
        dialect,
        source,
    }
}

/// Send each command in turn.
pub(crate) fn send_all<T: crate::device::transport::Transport>(
    port: &mut crate::device::scpi::ScpiPort<T>,
    commands: &[String],
) -> Result<(), ScopeError> {
    Ok(port.send_lines(commands)?)
}

/// Read `points` samples of `preamble`'s encoding in chunks of at most `chunk_points`, calling
/// `request(start, count)` to send the commands for each chunk and then reading its block;
/// `prefix_marker` skips a text prefix before each block (Siglent's `C1:WF DAT2,`).
///
/// Replies out of step with the commands (a repeated frame, a late answer) are caught without
/// a round trip of their own, because every reply is checked for its kind and its length: a
/// repeated preamble meets the block reader as text (`NotABlock`); a block of the wrong length
/// is refused (the cap, then the count); a repeated last block is left queued where the next
/// reply, always a line (a status poll, `*OPC?` or a preamble), is due, and no line parser
/// takes a `#` block. The one shift those checks cannot see is a chunk repeated in place of
/// the next one of the same length: so a chunk byte-identical to the one before it (which
/// real data almost never gives, a flat record may) is followed by an `*OPC?` sync, whose
/// answer must be `1` and not the chunk that should have come.
pub(crate) fn read_chunks<T: crate::device::transport::Transport>(
    port: &mut crate::device::scpi::ScpiPort<T>,
    preamble: &Preamble,
    chunk_points: usize,
    skip_prefix: bool,
    mut request: impl FnMut(
        &mut crate::device::scpi::ScpiPort<T>,
        usize,
        usize,
    ) -> Result<(), ScopeError>,
) -> Result<Vec<u8>, ScopeError> {
    let width = preamble.encoding.bytes_per_sample();
    let total_bytes = preamble.points * width;
    let mut raw = Vec::with_capacity(total_bytes.min(64 << 20));
    let mut start = 0;
    let mut previous: Option<std::ops::Range<usize>> = None;
    while start < preamble.points {
        let count = chunk_points.min(preamble.points - start);
        request(port, start, count)?;
        if skip_prefix {
            port.read_until(b'#', 256, "the waveform data")?;
        }
        let before = raw.len();
        port.read_block_into(&mut raw, count * width, "the waveform data")?;
        let got = raw.len() - before;
        if got != count * width {
            return Err(ScopeError::WaveformLength {
                device: port.describe(),
                expected: count * width,
                got,
            });
        }
        if let Some(last) = previous.take()
            && raw[last.clone()] == raw[before..]
        {
            sync(port)?;
        }
        previous = Some(before..raw.len());
        start += count;
    }
    Ok(raw)
}

/// `*OPC?` must answer `1` next: anything else means the replies are out of step.
fn sync<T: crate::device::transport::Transport>(
    port: &mut crate::device::scpi::ScpiPort<T>,
) -> Result<(), ScopeError> {
    let reply = port.query("*OPC?")?;
    if reply.trim().rsplit(' ').next() != Some("1") {
        return Err(ScpiError::BadReply {
            device: port.describe(),
            command: "*OPC? after two identical waveform chunks".to_string(),
            reply: crate::device::scpi::preview(reply.as_bytes()),
            expected: "1; the replies are out of step with the commands".to_string(),
        }
        .into());
    }
    Ok(())
}

/// Query a positive number such as a scale: the reply's last word, a unit suffix allowed
/// (`1.000000e-03`, `+1.00E-03`, `C1:VDIV 1.00E-03V`, `:CH1:SCALE 1.0E-3`).
pub(crate) fn query_positive<T: crate::device::transport::Transport>(
    port: &mut crate::device::scpi::ScpiPort<T>,
    query: &str,
) -> Result<f64, ScopeError> {
    let reply = port.query(query)?;
    let word = reply.split_whitespace().last().unwrap_or("");
    let number = word.trim_end_matches(|c: char| c.is_ascii_alphabetic() || c == '/');
    match number.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(ScpiError::BadReply {
            device: port.describe(),
            command: query.to_string(),
            reply: crate::device::scpi::preview(reply.as_bytes()),
            expected: "a positive number".to_string(),
        }
        .into()),
    }
}

/// Query a finite number such as an offset or a level (any sign), read as [`query_positive`]
/// reads a scale.
pub(crate) fn query_number<T: crate::device::transport::Transport>(
    port: &mut crate::device::scpi::ScpiPort<T>,
    query: &str,
) -> Result<f64, ScopeError> {
    let reply = port.query(query)?;
    let word = reply.split_whitespace().last().unwrap_or("");
    // The last field of a list (`AVERAGE,16`), then a unit suffix (`V`, `S`, `Sa/s`).
    let field = word.rsplit(',').next().unwrap_or("");
    let number = field.trim_end_matches(|c: char| c.is_ascii_alphabetic() || c == '/');
    match number.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ScpiError::BadReply {
            device: port.describe(),
            command: query.to_string(),
            reply: crate::device::scpi::preview(reply.as_bytes()),
            expected: "a number".to_string(),
        }
        .into()),
    }
}

/// Format a number the way SCPI's NR3 accepts it.
pub(crate) fn nr3(value: f64) -> String {
    format!("{value:e}")
}

/// The driver for `dialect` over `transport`, behind the common interface.
pub fn driver_for<T: crate::device::transport::Transport + 'static>(
    dialect: Dialect,
    transport: T,
) -> Box<dyn Oscilloscope> {
    match dialect {
        Dialect::Rigol => Box::new(rigol::Rigol::new(transport)),
        Dialect::Siglent => Box::new(siglent::Siglent::new(transport)),
        Dialect::Keysight => Box::new(keysight::Keysight::new(transport)),
        Dialect::Tektronix => Box::new(tektronix::Tektronix::new(transport)),
    }
}
