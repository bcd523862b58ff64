//! The factories of the instruments with bytes behind them (USBTMC, TCP socket, VXI-11, HiSLIP,
//! serial port):
//! open the transport, ask `*IDN?`, and give the transport to the driver of the dialect its
//! maker speaks. A `tprf` mock served over such a link is asked what it simulates.

use super::connection::{ConnectError, ConnectOptions, Connection};
use super::factory::{Listed, ScopeFactory};
use crate::capture::Provenance;
use crate::device::discovery::list_serial_ports;
use crate::device::resource::Resource;
use crate::device::scope::{Dialect, ScopeError, driver_for};
use crate::device::scpi::{Identity, ScpiError, ScpiPort, preview};
use crate::device::transport::Transport;
use crate::device::transport::open::open;
use crate::device::transport::usbtmc::nusb_backend;

/// A factory of instruments reached through a transport: what differs between USBTMC, TCP
/// sockets and serial ports is which resources are theirs and how their instruments are found;
/// opening is the same (the transport, then `*IDN?`, then the maker's driver).
pub struct TransportFactory {
    kind: &'static str,
    selects: fn(&Resource) -> bool,
    list: fn() -> Result<Vec<Listed>, String>,
}

/// USB test instruments, through USBTMC.
pub static USBTMC: TransportFactory = TransportFactory {
    kind: "USBTMC",
    selects: |resource| matches!(resource, Resource::Usb { .. }),
    list: list_usbtmc,
};

/// Raw SCPI over a TCP socket. Instruments on a network are named by their address, not
/// scanned for, so it lists nothing.
pub static TCP_SOCKET: TransportFactory = TransportFactory {
    kind: "TCP socket",
    selects: |resource| matches!(resource, Resource::Tcp { .. }),
    list: || Ok(Vec::new()),
};

/// VXI-11 instruments (`TCPIP0::HOST::INSTR`): named, so it lists nothing (the network is
/// scanned, by portmapper broadcast and DNS-SD, only when asked: `tprf devices --lan`).
pub static VXI11: TransportFactory = TransportFactory {
    kind: "VXI-11",
    selects: |resource| matches!(resource, Resource::Vxi11 { .. }),
    list: || Ok(Vec::new()),
};

/// HiSLIP instruments (`TCPIP0::HOST::hislip0::INSTR`): named, not scanned for.
pub static HISLIP: TransportFactory = TransportFactory {
    kind: "HiSLIP",
    selects: |resource| matches!(resource, Resource::Hislip { .. }),
    list: || Ok(Vec::new()),
};

/// Serial ports, USB-serial adapters included.
pub static SERIAL: TransportFactory = TransportFactory {
    kind: "serial port",
    selects: |resource| matches!(resource, Resource::Serial { .. }),
    list: list_serial,
};

impl ScopeFactory for TransportFactory {
    fn kind(&self) -> &'static str {
        self.kind
    }
    fn selects(&self, resource: &Resource) -> bool {
        (self.selects)(resource)
    }
    fn list(&self) -> Result<Vec<Listed>, String> {
        (self.list)()
    }
    fn open(
        &self,
        resource: &Resource,
        options: &ConnectOptions,
    ) -> Result<Connection, ConnectError> {
        open_bytes(resource, options)
    }
}

/// The USB instruments that have a USBTMC interface and a serial number (what a resource
/// string needs); `tprf devices` also shows the others, with what is missing.
fn list_usbtmc() -> Result<Vec<Listed>, String> {
    let found = nusb_backend::list_instruments().map_err(|e| e.to_string())?;
    Ok(found
        .iter()
        .filter_map(|device| {
            Some(Listed {
                resource: device.resource()?.to_string(),
                description: device.maker_and_model(),
            })
        })
        .collect())
}

fn list_serial() -> Result<Vec<Listed>, String> {
    Ok(list_serial_ports()?
        .into_iter()
        .map(|port| Listed {
            resource: port.resource().to_string(),
            description: port.kind,
        })
        .collect())
}

/// Open the transport `resource` names and drive the scope behind it.
fn open_bytes(resource: &Resource, options: &ConnectOptions) -> Result<Connection, ConnectError> {
    let canonical = resource.to_string();
    let transport = open(resource, options.io_timeout).map_err(|e| ConnectError::Open {
        resource: canonical.clone(),
        message: e.to_string(),
    })?;
    identify_and_drive(transport, canonical)
}

/// The serial number every `tprf` mock scope reports (`MOCK-TPRF-0001`, ...).
const MOCK_SERIAL_PREFIX: &str = "MOCK-TPRF-";

/// Ask a `tprf` mock (over TCP, say) what it simulates: one JSON line to `TPRF:PROVenance?`.
fn ask_provenance<T: Transport>(port: &mut ScpiPort<T>) -> Result<Provenance, ConnectError> {
    let reply = port.query("TPRF:PROVenance?").map_err(ScopeError::from)?;
    serde_json::from_str(&reply).map_err(|e| {
        ScopeError::Scpi(ScpiError::BadReply {
            device: port.describe(),
            command: "TPRF:PROVenance?".to_string(),
            reply: preview(reply.as_bytes()),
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
