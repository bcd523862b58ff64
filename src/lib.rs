//! tprf: transient rendering after Smith and Skorupski, from scene file to time-resolved response.
//!
//! Data flows one way: [`scene`] (typed, validated input) feeds [`render`] (the light-transport
//! solvers, pure computation), which produces a [`tprf::Tprf`]; [`output`] writes it to files.
//! [`sensor`] turns a TPRF into what a real sensor reports; [`calibrate`] fits sensor models to
//! real captures. The physics core (`geometry`, `render`, `tprf`, the pure parts of `sensor`)
//! does no I/O.
//!
//! Instruments stand in layers: [`device`] (transports, SCPI, scope drivers) imports nothing
//! above the ground floor; [`capture`] records what a device measured; [`mock`] is the one part
//! where simulation meets devices, at the byte level; [`open`] opens any of them, real,
//! simulated or recorded, by resource string.

pub mod calibrate;
pub mod capture;
pub mod compare;
pub mod device;
pub mod export;
pub mod files;
pub mod geometry;
pub mod import;
pub mod json_file;
pub mod mock;
pub mod open;
pub mod output;
pub mod random;
pub mod render;
pub mod report;
pub mod scene;
pub mod sensor;
pub mod stability;
pub mod stream;
#[cfg(any(test, feature = "test-support"))]
pub mod test_support;
pub mod tprf;
pub mod units;
