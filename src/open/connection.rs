//! What opening an instrument hands back and needs, shared by every factory and the registry:
//! the options of a connection ([`ConnectOptions`]), the connected scope ([`Connection`]) and
//! why it could not be opened ([`ConnectError`]).

use crate::capture::{CaptureError, Provenance};
use crate::device::resource::ResourceError;
use crate::device::scope::{Oscilloscope, ScopeError};
use crate::device::scpi::Identity;
use crate::mock::listed_mock_names;
use crate::mock::source::SourceError;
use std::path::PathBuf;
use std::time::Duration;

/// What `connect` needs beyond the resource string.
#[derive(Debug, Clone)]
pub struct ConnectOptions {
    /// Timeout of each read and write.
    pub io_timeout: Duration,
    /// Mock scopes: the scene to render (default: the built-in plane), the memory depth, the
    /// seed of the render and the noise, and the scale channels start at (`None`: autoscale).
    pub mock_scene: Option<PathBuf>,
    pub mock_record_points: usize,
    pub mock_seed: u64,
    pub mock_volts_per_div: Option<f64>,
    /// The unknowns a mock rig hides (cable delay, gain, offset); none by default.
    pub mock_rig: Option<crate::capture::MockRig>,
    /// A mock rig's trigger output wired to the mock scope's trigger input (`tprf capture
    /// --rig mock::tprf-rig`): each shot then waits for the rig to fire.
    pub mock_trigger_line: Option<crate::mock::trigger_line::TriggerLine>,
}

impl Default for ConnectOptions {
    fn default() -> Self {
        ConnectOptions {
            io_timeout: Duration::from_secs(5),
            mock_scene: None,
            mock_record_points: 10_000,
            mock_seed: 1,
            mock_volts_per_div: None,
            mock_rig: None,
            mock_trigger_line: None,
        }
    }
}

/// A connected scope and what it is.
pub struct Connection {
    pub scope: Box<dyn Oscilloscope>,
    pub identity: Identity,
    /// The resource in canonical form.
    pub resource: String,
    /// Scene and sensor model when the scope is simulated in this process.
    pub simulated: Option<Provenance>,
}

#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    #[error(transparent)]
    Resource(#[from] ResourceError),
    #[error("mock::{name}: no such mock scope; use {}", listed_mock_names())]
    UnknownMock { name: String },
    #[error(transparent)]
    MockScene(#[from] SourceError),
    #[error(transparent)]
    Replay(#[from] CaptureError),
    #[error("{message}")]
    Open { resource: String, message: String },
    #[error(transparent)]
    Scope(#[from] ScopeError),
    #[error(
        "{resource}: {identity} is not a scope dialect this tool speaks (Rigol, Siglent, Keysight/Agilent, Tektronix)"
    )]
    UnknownMaker {
        resource: String,
        identity: Identity,
    },
    /// A factory was handed a resource of another kind (the registry never does this).
    #[error("{resource} is not a {kind} resource")]
    WrongFactory {
        resource: String,
        kind: &'static str,
    },
}
