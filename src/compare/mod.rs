//! Putting a measurement beside its simulation: the nuisance parameters a user cannot know
//! (gain, background floor, time offset) fitted by maximum likelihood under the measurement's
//! noise model ([`nuisance`]), on a simulated curve that can be shifted by any fraction of a bin
//! ([`shift`]); how well the fitted simulation then explains the record ([`metrics`]); and a
//! histogram record against a rendered TPRF through the sensor model ([`record`]); a sweep of
//! records with the sensor unit's parameters fitted once across it ([`sweep`]), started from a
//! sensor model and judged in sample and held out ([`unit_fit`], [`unit_report`]).

pub mod channel;
pub mod eigen;
pub mod expected;
pub mod metrics;
pub mod mounting;
pub mod nuisance;
pub mod observability;
pub mod record;
pub mod report;
pub mod run;
pub mod shift;
pub mod sweep;
pub mod unit_fit;
pub mod unit_report;
pub mod zone_paths;
