//! Writing a [`Tprf`](crate::tprf::Tprf) to files: CSV for spreadsheets, JSON with full metadata,
//! `.npy` images and `.npz` archives (with the axes, layers and units) for numpy; and reading the
//! JSON back.

mod csv;
mod json;
mod npy;
mod npz;
mod read;

pub use self::csv::write_csv;
pub use self::json::{Provenance, to_json};
pub use self::npy::write_npy;
pub use self::npz::write_npz;
pub use self::read::{ReadError, parse_tprf_json, read_tprf_json};

/// Column names shared by the CSV and JSON writers: `bounce_0..bounce_K`, then `beyond_K`.
pub fn layer_names(max_bounce: usize) -> Vec<String> {
    let mut names: Vec<String> = (0..=max_bounce).map(|k| format!("bounce_{k}")).collect();
    names.push(format!("beyond_{max_bounce}"));
    names
}
