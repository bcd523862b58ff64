//! The result of a transient render: the time axis, per-bounce layers, variances and what was left out.

mod axis;
mod result;

pub use axis::TimeAxis;
pub use result::{LeftOut, PixelLayout, Quantity, Sampling, Tprf, std_error_f32};
