//! What tests need to make instruments misbehave or to stand in for them: the fault catalogue
//! and its wrappers ([`faults`]), a scripted instrument ([`scripted`]), and a USBTMC device
//! emulated in memory ([`emulated_usbtmc`]), so the USB host code runs without hardware.
//!
//! Compiled into the library's own tests, and for integration tests and benches through the
//! `test-support` feature (which `cargo test` turns on through the package's dev-dependency on
//! itself); a normal build leaves it out.

pub mod emulated_usbtmc;
pub mod faults;
pub mod scripted;
