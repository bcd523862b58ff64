//! `replay::PATH`: a recorded capture served through the [`Oscilloscope`] interface, so every
//! consumer of a scope works offline on recorded data, bit for bit, and the factory that opens
//! it by resource string.
//!
//! The capture is read and verified (checksums, rows) when the replay device is opened. Settings
//! commands are accepted and ignored: the data are what was recorded with the settings in
//! `capture.json`. Each `single` moves on to the next recorded shot. Only a recorded scope
//! capture can be served: a histogram capture has no waveforms, and an imported one has no
//! dialect or settings to answer with.

use super::connection::{ConnectError, ConnectOptions, Connection};
use super::factory::{Listed, ScopeFactory};
use crate::capture::{Capture, CaptureError, Manifest, read_capture};
use crate::device::resource::Resource;
use crate::device::scope::{
    ChannelSetup, Dialect, Oscilloscope, Preamble, ScopeError, ScopeSettings, Timebase, Trigger,
    Waveform,
};
use crate::device::scpi::Identity;
use std::path::Path;
use std::time::Duration;

pub struct ReplayScope {
    capture: Capture,
    dialect: Dialect,
    settings: ScopeSettings,
    instrument: Identity,
    /// Shots armed so far; shot `armed - 1` is the one being read.
    armed: usize,
    name: String,
}

impl ReplayScope {
    pub fn open(path: &Path) -> Result<ReplayScope, CaptureError> {
        let capture = read_capture(path)?;
        let scope = capture.scope_manifest();
        let instrument = scope.map(|m| m.instrument.clone());
        let (Some(dialect), Some(settings), Some(instrument)) = (
            scope.and_then(|m| m.dialect),
            scope.and_then(|m| m.settings),
            instrument,
        ) else {
            let what = match &capture.manifest {
                Manifest::Histogram(_) => "a histogram capture, not scope shots".to_string(),
                Manifest::Scope(m) => format!(
                    "imported ({}), with no scope dialect or settings",
                    m.imported.as_ref().map_or("?", |i| i.importer.as_str())
                ),
            };
            return Err(CaptureError::Refused {
                path: path.to_path_buf(),
                problem: format!(
                    "{what}: `tprf replay PATH` reads and verifies it, but it cannot be served as a replay:: scope"
                ),
            });
        };
        Ok(ReplayScope {
            name: format!("replay::{}", path.display()),
            capture,
            dialect,
            settings,
            instrument,
            armed: 0,
        })
    }

    pub fn capture(&self) -> &Capture {
        &self.capture
    }

    /// The dialect and settings the capture was recorded with.
    pub fn recorded_as(&self) -> (Dialect, ScopeSettings) {
        (self.dialect, self.settings)
    }

    fn current(&self) -> Result<&Waveform, ScopeError> {
        // Reading before any single shot gives the first record, as a scope shows its last.
        let index = self.armed.max(1) - 1;
        self.capture
            .shots()
            .get(index)
            .map(|s| &s.waveform)
            .ok_or_else(|| ScopeError::ReplayExhausted {
                device: self.name.clone(),
                shots: self.capture.shots().len(),
            })
    }
}

impl Oscilloscope for ReplayScope {
    fn dialect(&self) -> Dialect {
        self.dialect
    }
    fn describe(&self) -> String {
        self.name.clone()
    }
    fn identify(&mut self) -> Result<Identity, ScopeError> {
        Ok(self.instrument.clone())
    }
    fn set_channel(&mut self, _: u8, _: &ChannelSetup) -> Result<(), ScopeError> {
        Ok(())
    }
    /// The scale the capture was recorded at.
    fn read_volts_per_div(&mut self, _: u8) -> Result<f64, ScopeError> {
        Ok(self.settings.vertical.volts_per_div)
    }
    fn set_timebase(&mut self, _: &Timebase) -> Result<(), ScopeError> {
        Ok(())
    }
    fn set_trigger(&mut self, _: &Trigger) -> Result<(), ScopeError> {
        Ok(())
    }
    fn set_averaging(&mut self, _: u32) -> Result<(), ScopeError> {
        Ok(())
    }
    fn sync(&mut self) -> Result<(), ScopeError> {
        // Nothing is in flight: a replay carries out each call before it returns.
        Ok(())
    }
    fn single(&mut self) -> Result<(), ScopeError> {
        if self.armed >= self.capture.shots().len() {
            return Err(ScopeError::ReplayExhausted {
                device: self.name.clone(),
                shots: self.capture.shots().len(),
            });
        }
        self.armed += 1;
        Ok(())
    }
    fn wait_for_trigger(&mut self, _: Duration) -> Result<(), ScopeError> {
        self.current().map(|_| ())
    }
    fn read_preamble(&mut self, _: u8) -> Result<Preamble, ScopeError> {
        let w = self.current()?;
        Ok(Preamble {
            points: w.len(),
            encoding: w.encoding,
            t0_s: w.t0_s,
            dt_s: w.dt_s,
            formula: w.formula,
            units: w.units.clone(),
            text: w.preamble_text.clone(),
        })
    }
    fn read_raw(&mut self, channel: u8) -> Result<(Preamble, Vec<u8>), ScopeError> {
        let preamble = self.read_preamble(channel)?;
        Ok((preamble, self.current()?.raw.clone()))
    }
    fn read_waveform(&mut self, _: u8) -> Result<Waveform, ScopeError> {
        self.current().cloned()
    }
}

/// Recorded captures, `replay::PATH`.
pub struct ReplayFactory;

impl ScopeFactory for ReplayFactory {
    fn kind(&self) -> &'static str {
        "replay"
    }
    fn selects(&self, resource: &Resource) -> bool {
        matches!(resource, Resource::Replay { .. })
    }
    /// Nothing: a capture is named by its folder, not searched for.
    fn list(&self) -> Result<Vec<Listed>, String> {
        Ok(Vec::new())
    }
    fn open(&self, resource: &Resource, _: &ConnectOptions) -> Result<Connection, ConnectError> {
        let Resource::Replay { path } = resource else {
            return Err(ConnectError::WrongFactory {
                resource: resource.to_string(),
                kind: self.kind(),
            });
        };
        let mut scope = ReplayScope::open(path)?;
        let identity = scope.identify()?;
        Ok(Connection {
            scope: Box::new(scope),
            identity,
            resource: resource.to_string(),
            simulated: None,
        })
    }
}
