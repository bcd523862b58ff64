//! Opening an instrument by resource string, above both `device` (transports, drivers) and
//! `capture` (the bundles replay serves): a registry of factories, one per kind of resource
//! ([`factory`]), and [`connect`], which hands a resource string to the factory of its kind.
//!
//! The simulated scopes are opened here too ([`mock`]), which is why this part sits above
//! `mock` as well: nothing below it needs to know that a scope can be simulated or recorded.

pub mod bytes;
pub mod connect;
pub mod factory;
pub mod mock;
pub mod replay;

pub use connect::{ConnectError, ConnectOptions, Connection, connect};
pub use factory::{FACTORIES, Listed, ScopeFactory, factory_for};
pub use replay::ReplayScope;
