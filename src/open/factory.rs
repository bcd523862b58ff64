//! What a scope factory is: one kind of resource string (USBTMC, TCP socket, serial port,
//! mock, replay), able to list what it reaches and to open a resource it selects.
//!
//! The shape follows probe-rs's `ProbeFactory`: opening by resource string asks each factory in
//! turn whether the resource is its kind, so a new kind of instrument link is one more factory
//! in the registry ([`super::registry::FACTORIES`]), not one more arm in every caller.

use super::connection::{ConnectError, ConnectOptions, Connection};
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
