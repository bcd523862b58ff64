//! Instruments: transports that move bytes, drivers that speak an instrument's dialect over any
//! transport, resource strings that name a device, and discovery of what is plugged in.
//!
//! This part stands on the ground floor only (`units`, std, crates): it knows nothing of the
//! renderer, the sensor model, the capture bundle, or the simulated and recorded scopes, which
//! live above it (`mock`, `open`) and reach it through the same bytes a real instrument sends.

pub mod discovery;
pub mod lan;
pub mod local_scopes;
pub mod resource;
pub mod rig;
pub mod scope;
pub mod scpi;
pub mod transport;
