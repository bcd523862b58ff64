//! Sensor calibration against real captures: the TMF8820 plane-distance sweep (read in
//! [`dataset`]) rendered record by record and fitted with the unit's timing once across it
//! ([`sweep`], through `compare::sweep`), the table, plot and report data ([`report`]), and the
//! closed-form plane ([`plane`]), kept as the test oracle of the rendered zones.

pub mod dataset;
pub mod plane;
pub mod report;
pub mod sweep;
