//! Instruments: transports that move bytes, drivers that speak an instrument's dialect over any
//! transport, resource strings that name a device, and the mock and replay devices.
//!
//! Drivers never import the renderer; the mock instruments are the one place where simulation
//! feeds a device, and they do it through the same bytes a real instrument sends.

pub mod connect;
pub mod discovery;
pub mod replay;
pub mod resource;
pub mod scope;
pub mod scpi;
pub mod transport;
