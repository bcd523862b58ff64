//! Random numbers keyed by identity, shared by the renderer and the sensor's noise model: the
//! counter-based [`SampleRng`] stream and the variates (normal, Poisson) drawn from it, and the
//! randomised Sobol points ([`sobol`]) that stratify a pixel's samples.
//!
//! A value depends only on (seed, work item, sample index), never on threads or scheduling, so
//! the same seed gives the same bits however the work is split.

pub mod sobol;
mod stream;
mod variates;

pub use stream::SampleRng;
pub use variates::{poisson, standard_normal};
