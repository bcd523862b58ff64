//! The registry of scope factories ([`FACTORIES`]), the only place that knows every kind, and
//! [`connect`]: from a resource string to a ready [`Oscilloscope`](crate::device::scope::Oscilloscope),
//! through the factory of its kind.
//!
//! `mock::NAME` builds a simulated scope in this process (rendering its scene first);
//! `replay::PATH` opens a recorded capture; anything else is opened as a transport (TCP,
//! VXI-11, HiSLIP, serial, USBTMC), asked `*IDN?`, and given the driver of the dialect its maker speaks.

use super::bytes::{HISLIP, SERIAL, TCP_SOCKET, USBTMC, VXI11};
use super::connection::{ConnectError, ConnectOptions, Connection};
use super::factory::ScopeFactory;
use super::mock::MockFactory;
use super::replay::ReplayFactory;
use crate::device::resource::{self, Resource};

/// Every factory, in the order `tprf devices` lists their kinds.
pub static FACTORIES: &[&dyn ScopeFactory] = &[
    &USBTMC,
    &SERIAL,
    &TCP_SOCKET,
    &VXI11,
    &HISLIP,
    &MockFactory,
    &ReplayFactory,
];

/// The factory that opens `resource`.
pub fn factory_for(resource: &Resource) -> Option<&'static dyn ScopeFactory> {
    FACTORIES.iter().copied().find(|f| f.selects(resource))
}

/// Open `resource` and identify the scope behind it.
pub fn connect(text: &str, options: &ConnectOptions) -> Result<Connection, ConnectError> {
    let parsed = resource::parse(text)?;
    match factory_for(&parsed) {
        Some(factory) => factory.open(&parsed, options),
        None => Err(ConnectError::WrongFactory {
            resource: parsed.to_string(),
            kind: "known",
        }),
    }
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
            "TCPIP0::10.0.0.2::INSTR",
            "TCPIP0::10.0.0.2::hislip0::INSTR",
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
