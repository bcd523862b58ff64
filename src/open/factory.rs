//! The registry of scope factories: one per kind of resource string (USBTMC, TCP socket, serial
//! port, mock, replay), each able to list what it reaches and to open a resource it selects.
//!
//! The shape follows probe-rs's `ProbeFactory`: opening by resource string asks each factory in
//! turn whether the resource is its kind, so a new kind of instrument link is one more factory
//! in [`FACTORIES`], not one more arm in every caller.

use super::bytes::{SERIAL, TCP_SOCKET, USBTMC};
use super::connect::{ConnectError, ConnectOptions, Connection};
use super::mock::MockFactory;
use super::replay::ReplayFactory;
use crate::device::resource::Resource;

/// An instrument a factory can reach now, and the resource string that opens it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Listed {
    pub resource: String,
    /// Maker and model, or what the entry is ("Rigol DS1000Z dialect").
    pub description: String,
}

/// One kind of resource: how to find its instruments and how to open one.
pub trait ScopeFactory: Sync {
    /// The kind, for messages: "USBTMC", "TCP socket", "serial port", "mock", "replay".
    fn kind(&self) -> &'static str;

    /// Whether `resource` is this factory's to open.
    fn selects(&self, resource: &Resource) -> bool;

    /// What this factory reaches now; the reason when it cannot tell (no USB access in a
    /// container, no serial subsystem). Kinds that are named rather than found (a host on the
    /// network, a capture on disk) list nothing.
    fn list(&self) -> Result<Vec<Listed>, String>;

    /// Open `resource`, one this factory [`selects`](ScopeFactory::selects), and identify it.
    fn open(
        &self,
        resource: &Resource,
        options: &ConnectOptions,
    ) -> Result<Connection, ConnectError>;
}

/// Every factory, in the order `tprf devices` lists their kinds.
pub static FACTORIES: &[&dyn ScopeFactory] =
    &[&USBTMC, &SERIAL, &TCP_SOCKET, &MockFactory, &ReplayFactory];

/// The factory that opens `resource`.
pub fn factory_for(resource: &Resource) -> Option<&'static dyn ScopeFactory> {
    FACTORIES.iter().copied().find(|f| f.selects(resource))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::resource::parse;

    #[test]
    fn every_kind_of_resource_has_exactly_one_factory() {
        for text in [
            "USB0::0x1AB1::0x04CE::DS1ZA1::INSTR",
            "TCPIP0::10.0.0.2::5025::SOCKET",
            "ASRL/dev/ttyACM0::INSTR",
            "mock::rigol-ds1000z",
            "replay::captures/plane",
        ] {
            let resource = parse(text).unwrap();
            let selecting: Vec<&str> = FACTORIES
                .iter()
                .filter(|f| f.selects(&resource))
                .map(|f| f.kind())
                .collect();
            assert_eq!(selecting.len(), 1, "{text}: {selecting:?}");
        }
    }

    #[test]
    fn the_mock_factory_lists_the_names_it_opens_and_named_kinds_list_nothing() {
        let listed = MockFactory.list().unwrap();
        assert_eq!(listed.len(), 4);
        for entry in &listed {
            let resource = parse(&entry.resource).unwrap();
            assert_eq!(factory_for(&resource).map(|f| f.kind()), Some("mock"));
        }
        assert_eq!(TCP_SOCKET.list(), Ok(Vec::new()));
        assert_eq!(ReplayFactory.list(), Ok(Vec::new()));
    }
}
