//! Opening an instrument by resource string, above both `device` (transports, drivers) and
//! `capture` (the bundles replay serves): factories, one per kind of resource ([`factory`]),
//! and their registry ([`registry`]), whose [`connect`] hands a resource string to the factory
//! of its kind.
//!
//! Within, the files import one way: [`connection`] (the shared types) <- [`factory`] (the
//! trait) <- [`bytes`], [`mock`], [`replay`] (the factories) <- [`registry`].
//!
//! The simulated scopes are opened here too ([`mock`]), which is why this part sits above
//! `mock` as well: nothing below it needs to know that a scope can be simulated or recorded.

pub mod bytes;
pub mod connection;
pub mod factory;
pub mod mock;
pub mod registry;
pub mod replay;

pub use connection::{ConnectError, ConnectOptions, Connection};
pub use factory::{Listed, ScopeFactory};
pub use registry::{FACTORIES, connect, factory_for};
pub use replay::ReplayScope;
