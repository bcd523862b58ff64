//! The time axis of a TPRF and of every sensor signal: uniform bins, read in seconds or in metres
//! of optical path, each exact in the unit it was given in.

use crate::units::{SPEED_OF_LIGHT_M_PER_S, s_from_path_m};

/// Which pair of numbers an axis was given as; the other pair is derived from it once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum GivenIn {
    PathMetres,
    Seconds,
}

/// Uniform bins `[start + i w, start + (i + 1) w)`, i = 0..count, in seconds or, multiplied by the
/// speed of light, in metres of optical path.
///
/// The path tracer accumulates optical path and a scene is usually written in metres, so a
/// render's axis is given in metres ([`from_path_m`](Self::from_path_m)) and bins without a
/// seconds round trip. The sensor model's arithmetic is in seconds, so its grids are given in
/// seconds ([`from_seconds`](Self::from_seconds)), and it reads a render through
/// [`in_seconds`](Self::in_seconds). Edges are computed in the unit the axis was given in, so
/// neither side's numbers move by a last bit for the other's sake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeAxis {
    /// Start and bin width in metres of optical path: public because the renderer's inner loops
    /// read them directly. Derived (`seconds x c`) when the axis was given in seconds.
    pub start_m: f64,
    pub width_m: f64,
    pub count: usize,
    start_s: f64,
    width_s: f64,
    given_in: GivenIn,
}

impl TimeAxis {
    pub fn from_path_m(start_m: f64, width_m: f64, count: usize) -> Self {
        TimeAxis {
            start_m,
            width_m,
            count,
            start_s: s_from_path_m(start_m),
            width_s: s_from_path_m(width_m),
            given_in: GivenIn::PathMetres,
        }
    }

    pub fn from_seconds(start_s: f64, width_s: f64, count: usize) -> Self {
        TimeAxis {
            start_m: start_s * SPEED_OF_LIGHT_M_PER_S,
            width_m: width_s * SPEED_OF_LIGHT_M_PER_S,
            count,
            start_s,
            width_s,
            given_in: GivenIn::Seconds,
        }
    }

    /// The same bins given in seconds (start and width converted once), for arithmetic in seconds.
    pub fn in_seconds(&self) -> Self {
        TimeAxis::from_seconds(self.start_s, self.width_s, self.count)
    }

    pub fn start_s(&self) -> f64 {
        self.start_s
    }

    pub fn width_s(&self) -> f64 {
        self.width_s
    }

    pub fn end_m(&self) -> f64 {
        self.bin_start_m(self.count)
    }

    pub fn end_s(&self) -> f64 {
        self.edge_s(self.count)
    }

    /// Lower edge of bin `i` in metres of optical path.
    pub fn bin_start_m(&self, i: usize) -> f64 {
        self.start_m + self.width_m * i as f64
    }

    /// Edge `i` (0..=count) in seconds: the lower edge of bin `i`, the upper edge of bin `i - 1`.
    pub fn edge_s(&self, i: usize) -> f64 {
        match self.given_in {
            GivenIn::Seconds => self.start_s + self.width_s * i as f64,
            GivenIn::PathMetres => s_from_path_m(self.bin_start_m(i)),
        }
    }

    /// Lower and upper edge of bin `i` in seconds.
    pub fn bin_edges_s(&self, i: usize) -> (f64, f64) {
        (self.edge_s(i), self.edge_s(i + 1))
    }

    /// Middle of bin `i` in seconds.
    pub fn centre_s(&self, i: usize) -> f64 {
        match self.given_in {
            GivenIn::Seconds => self.start_s + self.width_s * (i as f64 + 0.5),
            GivenIn::PathMetres => s_from_path_m(self.start_m + self.width_m * (i as f64 + 0.5)),
        }
    }

    /// Whether `other` has the same bin width (relative tolerance 1e-12), so that one kernel
    /// serves every bin.
    pub fn same_width(&self, other: &TimeAxis) -> bool {
        (self.width_s - other.width_s).abs() <= 1e-12 * self.width_s.abs()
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
        let metres = TimeAxis::from_path_m(0.299_792_458, 0.01, 10);
        assert!((metres.start_s() - 1e-9).abs() < 1e-24);
        assert!((metres.end_s() - (1e-9 + 10.0 * 0.01 / 299_792_458.0)).abs() < 1e-22);
    }

    /// Each unit's edges are exact in it: metre edges for a render, second edges (start plus i
    /// widths, as the sensor model integrates them) for a grid given in seconds.
    #[test]
    fn edges_are_computed_in_the_unit_given() {
        let metres = TimeAxis::from_path_m(0.1, 0.3, 4);
        assert_eq!(metres.bin_start_m(3), 0.1 + 0.3 * 3.0);
        assert_eq!(metres.edge_s(3), (0.1 + 0.3 * 3.0) / 299_792_458.0);
        let seconds = TimeAxis::from_seconds(1e-10, 3e-11, 4);
        assert_eq!(seconds.edge_s(3), 1e-10 + 3e-11 * 3.0);
        assert_eq!(seconds.end_s(), 1e-10 + 3e-11 * 4.0);
        let read_in_seconds = metres.in_seconds();
        assert_eq!(read_in_seconds.start_s(), metres.start_s());
        assert_eq!(
            read_in_seconds.edge_s(3),
            metres.start_s() + metres.width_s() * 3.0
        );
    }
}
