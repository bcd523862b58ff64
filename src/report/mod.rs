//! Reports on renders: references to measure against, error figures, the convergence table and the error-against-time plot.
//!
//! Pure computation on strings and [`Tprf`](crate::tprf::Tprf)s: callers read and write the files.

mod error;
pub mod html;
mod plane;
mod plot;
mod reference;
mod table;
mod time_to_error;

pub use error::{
    ErrorFigures, REPORTED_BOUNCES, measure, measure_image_sum, relative_l1, relative_l2,
};
pub use plane::plane_reference;
pub use plot::{PlotError, SERIES_STROKE_WIDTH, Series, error_time_svg};
pub use reference::{Reference, ReferenceError};
pub use table::{ConvergenceRow, convergence_csv, convergence_csv_row, convergence_header};
pub use time_to_error::{TimeToError, time_to_error};
