//! `Measurement`: what a sensor reports for each pixel or zone, with its unit and what each
//! channel is.

use super::cw::CwEstimate;

/// How a measurement's channels are laid out in time.
#[derive(Debug, Clone, PartialEq)]
pub enum Channels {
    /// Histogram bins or samples: channel i covers `[start_s + i width_s, start_s + (i+1) width_s)`
    /// (or is sampled at its start, for a scope).
    Timed { start_s: f64, width_s: f64 },
    /// Named channels: gates, CW phase steps, a sampled sensitivity.
    Named(Vec<String>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub channels: Channels,
    /// Unit of every value (`counts`, `electrons`, `V`).
    pub unit: &'static str,
    /// Noisy values, `[pixel][channel]`, averaged over the shots.
    pub values: Vec<Vec<f64>>,
    /// The noise-free expectation of the same values (before ADC rounding for a scope).
    pub expected: Vec<Vec<f64>>,
    /// For CW readouts: the phase and depth each pixel reports from its noisy samples.
    pub cw: Option<Vec<CwEstimate>>,
    pub pixel_kind: String,
}

impl Measurement {
    pub fn channel_count(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }
}
