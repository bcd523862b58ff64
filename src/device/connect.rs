//! `device::connect`: from a resource string to a ready [`Oscilloscope`].
//!
//! `mock::DIALECT` builds a simulated scope in this process (rendering its scene first);
//! `replay::PATH` opens a recorded capture; anything else is opened by `transport::open` (TCP,
//! serial, USBTMC), asked `*IDN?`, and given the driver of the dialect its maker speaks.

use crate::capture::{CaptureError, Provenance};
use crate::device::replay::ReplayScope;
use crate::device::resource::{self, Resource, ResourceError};
use crate::device::scope::{Dialect, Oscilloscope, ScopeError, driver_for};
use crate::device::scpi::{Identity, ScpiPort};
use crate::device::transport::Transport;
use crate::device::transport::memory::MemoryTransport;
use crate::device::transport::open::open;
use crate::mock::source::SourceError;
use crate::mock::{MockScope, MockSource};
use std::path::PathBuf;
use std::sync::Arc;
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
}

impl Default for ConnectOptions {
    fn default() -> Self {
        ConnectOptions {
            io_timeout: Duration::from_secs(5),
            mock_scene: None,
            mock_record_points: 10_000,
            mock_seed: 1,
            mock_volts_per_div: None,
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
    #[error(
        "mock::{name}: no such mock scope; use mock::rigol, mock::siglent, mock::keysight or mock::tektronix"
    )]
    UnknownMock { name: String },
    #[error(transparent)]
    MockScene(#[from] SourceError),
    #[error(transparent)]
    Replay(#[from] CaptureError),
    #[error("{message}")]
    Open { resource: String, message: String },
    #[error(
        "{resource}: USB instruments are opened by the USBTMC transport, which this build does not have yet; use the scope's LAN socket (TCPIP0::HOST::5025::SOCKET) meanwhile"
    )]
    UsbUnavailable { resource: String },
    #[error(transparent)]
    Scope(#[from] ScopeError),
    #[error(
        "{resource}: {identity} is not a scope dialect this tool speaks (Rigol, Siglent, Keysight/Agilent, Tektronix)"
    )]
    UnknownMaker {
        resource: String,
        identity: Identity,
    },
}

/// Open `resource` and identify the scope behind it.
pub fn connect(text: &str, options: &ConnectOptions) -> Result<Connection, ConnectError> {
    let parsed = resource::parse(text)?;
    let canonical = parsed.to_string();
    match parsed {
        Resource::Mock { name } => {
            // `mock::rigol` or a model-flavoured name such as `mock::rigol-ds1000z`.
            let lower = name.to_ascii_lowercase();
            let dialect = Dialect::ALL
                .into_iter()
                .find(|d| lower.starts_with(d.name()))
                .ok_or(ConnectError::UnknownMock { name })?;
            let source = Arc::new(MockSource::from_scene(
                options.mock_scene.as_deref(),
                options.mock_seed,
            )?);
            let provenance = source.provenance.clone();
            let mut scope = MockScope::new(dialect, source, options.mock_record_points);
            if let Some(v) = options.mock_volts_per_div {
                scope = scope.with_power_on_scale(v);
            }
            let mut transport = MemoryTransport::new(scope, canonical.clone());
            let _ = transport.set_timeout(options.io_timeout);
            let mut scope = driver_for(dialect, transport);
            let identity = scope.identify()?;
            Ok(Connection {
                scope,
                identity,
                resource: canonical,
                simulated: Some(provenance),
            })
        }
        Resource::Replay { path } => {
            let mut scope = ReplayScope::open(&path)?;
            let identity = scope.identify()?;
            Ok(Connection {
                scope: Box::new(scope),
                identity,
                resource: canonical,
                simulated: None,
            })
        }
        other => {
            // Everything with bytes behind it (TCP, serial, USBTMC) is the transport layer's.
            let transport = open(&other, options.io_timeout).map_err(|e| ConnectError::Open {
                resource: canonical.clone(),
                message: e.to_string(),
            })?;
            identify_and_drive(transport, canonical)
        }
    }
}

/// The serial number every `tprf` mock scope reports (`MOCK-TPRF-0001`, ...).
const MOCK_SERIAL_PREFIX: &str = "MOCK-TPRF-";

/// Ask a `tprf` mock (over TCP, say) what it simulates: one JSON line to `TPRF:PROVenance?`.
fn ask_provenance<T: Transport>(port: &mut ScpiPort<T>) -> Result<Provenance, ConnectError> {
    let reply = port.query("TPRF:PROVenance?").map_err(ScopeError::from)?;
    serde_json::from_str(&reply).map_err(|e| {
        ScopeError::Scpi(crate::device::scpi::ScpiError::BadReply {
            device: port.describe(),
            command: "TPRF:PROVenance?".to_string(),
            reply: crate::device::scpi::preview(reply.as_bytes()),
            expected: format!("the mock's provenance as JSON ({e})"),
        })
        .into()
    })
}

/// Ask `*IDN?` over a plain SCPI port, then hand the transport to the maker's driver.
fn identify_and_drive<T: Transport + 'static>(
    transport: T,
    resource: String,
) -> Result<Connection, ConnectError> {
    let mut port = ScpiPort::new(transport);
    let reply = port.query("*IDN?").map_err(ScopeError::from)?;
    let identity = Identity::parse(&reply).map_err(|source| ScopeError::Identity {
        device: resource.clone(),
        source,
    })?;
    let dialect = Dialect::from_identity(&identity).ok_or_else(|| ConnectError::UnknownMaker {
        resource: resource.clone(),
        identity: identity.clone(),
    })?;
    let simulated = if identity.serial.starts_with(MOCK_SERIAL_PREFIX) {
        Some(ask_provenance(&mut port)?)
    } else {
        None
    };
    Ok(Connection {
        scope: driver_for(dialect, port.into_transport()),
        identity,
        resource,
        simulated,
    })
}
