//! tprf: transient rendering after Smith and Skorupski, from scene file to time-resolved response.
//!
//! Data flows one way: [`scene`] (typed, validated input) feeds [`render`] (the light-transport
//! solvers, pure computation), which produces a [`tprf::Tprf`]; [`output`] writes it to files.
//! [`sensor`] turns a TPRF into what a real sensor reports; [`calibrate`] fits sensor models to
//! real captures. The physics core (`geometry`, `render`, `tprf`, the pure parts of `sensor`)
//! does no I/O.

pub mod calibrate;
pub mod capture;
pub mod compare;
pub mod device;
pub mod geometry;
pub mod output;
pub mod render;
pub mod report;
pub mod scene;
pub mod sensor;
pub mod stability;
pub mod tprf;
pub mod units;
