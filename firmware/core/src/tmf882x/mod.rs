//! The ams TMF8820/8821 direct time-of-flight sensor on `embedded-hal` 1.0 I2C: its registers,
//! the driver (power-up, application download, configuration, measurement, histogram readout)
//! and the assembly of 30 byte-slice sub-packets into one 10 x 128 histogram frame.
//!
//! The register protocol was taken from the ams open-source host driver (the TMF8828 Arduino
//! driver's `tmf8828.c` and register header, which also drive the TMF8820/21);
//! firmware/README.md lists what those sources confirm and what they leave open.

mod assembler;
mod driver;
pub mod registers;

pub use assembler::{AssembleError, HistogramAssembler, SUBPACKETS};
pub use driver::{Tmf882x, Tmf882xConfig, Tmf882xError};
