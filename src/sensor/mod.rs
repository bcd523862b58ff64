//! The seed's sensor model: Measurement_i = Noise + Integral (TPRF * Light)(t) Sensitivity_i(t) dt.
//!
//! Pure parts (no I/O): [`light`] envelopes and their exact [`convolve`]ution with the
//! piecewise-constant TPRF, [`sensitivity`] envelopes integrated exactly, [`cw`] demodulation,
//! [`photons`], [`spad`] pile-up and Coates, [`analog`] filter and ADC, and [`pipeline`] that
//! chains them into a [`Measurement`], its noise drawn from [`crate::random`] like the renderer's.
//! [`preset`] reads sensor files (and the embedded presets); it is the one part that reads files.

pub mod analog;
pub mod convolve;
pub mod cw;
pub mod light;
pub mod measurement;
pub mod photons;
pub mod pipeline;
pub mod preset;
pub mod sensitivity;
pub mod spad;
pub mod special;
pub mod trace;

pub use light::LightEnvelope;
pub use measurement::Measurement;
pub use pipeline::{NoiseSettings, Readout, Sensor};
pub use preset::{PresetError, load_sensor, preset_names};
pub use trace::VoltageTrace;

/// A sensor setting that cannot be used, named by the field it came from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    #[error("{what}: {reason}")]
    Invalid { what: String, reason: String },
    #[error("the TPRF has {got} pixels but the sensor expects {expected} ({what})")]
    PixelCount {
        got: usize,
        expected: usize,
        what: String,
    },
}

impl SensorError {
    pub fn invalid(what: &str, reason: String) -> Self {
        SensorError::Invalid {
            what: what.to_string(),
            reason,
        }
    }
}
