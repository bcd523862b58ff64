//! The time axis of a TPRF: uniform bins, stored as optical path length so metre inputs stay exact.

use crate::units::{SPEED_OF_LIGHT_M_PER_S, s_from_path_m};

/// Uniform bins `[start + i w, start + (i + 1) w)`, i = 0..count.
///
/// Stored in optical path length (metres of light travel) because that is what the path tracer
/// accumulates; a scene written in metres then bins without a seconds round trip. Seconds are
/// derived at the interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeAxis {
    pub start_m: f64,
    pub width_m: f64,
    pub count: usize,
}

impl TimeAxis {
    pub fn from_path_m(start_m: f64, width_m: f64, count: usize) -> Self {
        TimeAxis {
            start_m,
            width_m,
            count,
        }
    }

    pub fn from_seconds(start_s: f64, width_s: f64, count: usize) -> Self {
        TimeAxis {
            start_m: start_s * SPEED_OF_LIGHT_M_PER_S,
            width_m: width_s * SPEED_OF_LIGHT_M_PER_S,
            count,
        }
    }

    pub fn end_m(&self) -> f64 {
        self.start_m + self.width_m * self.count as f64
    }

    pub fn start_s(&self) -> f64 {
        s_from_path_m(self.start_m)
    }

    pub fn width_s(&self) -> f64 {
        s_from_path_m(self.width_m)
    }

    pub fn end_s(&self) -> f64 {
        s_from_path_m(self.end_m())
    }

    /// Lower edge of bin `i` in metres of optical path.
    pub fn bin_start_m(&self, i: usize) -> f64 {
        self.start_m + self.width_m * i as f64
    }

    /// Lower and upper edge of bin `i` in seconds.
    pub fn bin_edges_s(&self, i: usize) -> (f64, f64) {
        (
            s_from_path_m(self.bin_start_m(i)),
            s_from_path_m(self.bin_start_m(i + 1)),
        )
    }

    /// The bin holding optical path `path_m`, or `None` outside the window.
    ///
    /// Bins are half-open, `[lower, upper)`; the division is done once, in f64, so a path
    /// that lands exactly on an edge goes to the later bin.
    pub fn bin_of_path_m(&self, path_m: f64) -> Option<usize> {
        let x = (path_m - self.start_m) / self.width_m;
        if !(x >= 0.0) {
            return None;
        }
        let i = x.floor();
        if i < self.count as f64 {
            Some(i as usize)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_are_half_open_and_bounded() {
        let axis = TimeAxis::from_path_m(1.0, 0.5, 4);
        assert_eq!(axis.bin_of_path_m(0.999), None);
        assert_eq!(axis.bin_of_path_m(1.0), Some(0));
        assert_eq!(axis.bin_of_path_m(1.49), Some(0));
        assert_eq!(axis.bin_of_path_m(1.5), Some(1));
        assert_eq!(axis.bin_of_path_m(2.99), Some(3));
        assert_eq!(axis.bin_of_path_m(3.0), None);
        assert_eq!(axis.bin_of_path_m(f64::NAN), None);
        assert_eq!(axis.end_m(), 3.0);
    }

    #[test]
    fn seconds_and_metres_describe_the_same_axis() {
        let axis = TimeAxis::from_seconds(1e-9, 1e-12, 10);
        assert!((axis.start_m - 0.299_792_458).abs() < 1e-15);
        assert!((axis.width_s() - 1e-12).abs() < 1e-24);
    }
}
