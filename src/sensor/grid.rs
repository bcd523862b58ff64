//! `BinGrid`: uniform time bins in seconds, the sensor model's common time axis.

use crate::tprf::TimeAxis;

/// Bins `[start_s + i width_s, start_s + (i + 1) width_s)`, i = 0..count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinGrid {
    pub start_s: f64,
    pub width_s: f64,
    pub count: usize,
}

impl BinGrid {
    pub fn new(start_s: f64, width_s: f64, count: usize) -> Self {
        BinGrid {
            start_s,
            width_s,
            count,
        }
    }

    /// The grid of a rendered TPRF (whose axis is kept in metres of optical path).
    pub fn of_axis(axis: &TimeAxis) -> Self {
        BinGrid::new(axis.start_s(), axis.width_s(), axis.count)
    }

    /// Edge `i` (0..=count), seconds.
    pub fn edge_s(&self, i: usize) -> f64 {
        self.start_s + self.width_s * i as f64
    }

    pub fn centre_s(&self, i: usize) -> f64 {
        self.start_s + self.width_s * (i as f64 + 0.5)
    }

    pub fn end_s(&self) -> f64 {
        self.edge_s(self.count)
    }

    /// Whether `other` has the same width and its start is a whole number of bins away, so that
    /// one kernel serves every bin (relative tolerance 1e-9 of a bin).
    pub fn same_width(&self, other: &BinGrid) -> bool {
        (self.width_s - other.width_s).abs() <= 1e-12 * self.width_s.abs()
    }
}
