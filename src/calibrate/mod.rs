//! Sensor calibration against real captures: the TMF8820 plane-distance sweep (read in
//! [`dataset`]), its closed-form forward model ([`plane`]), the fit of the sensor's timing
//! calibration and the per-record scores ([`fit`]), held-out checks that score only records the
//! fit did not see ([`held_out`]), and the table and plot ([`report`]).

pub mod dataset;
pub mod fit;
pub mod held_out;
pub mod plane;
pub mod report;
pub mod sweep;
