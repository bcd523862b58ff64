//! Axis ranges and tick positions at "nice" numbers (1, 2 or 5 times a power of ten), so a
//! reader can interpolate between labels at a glance.

/// A closed range of data values an axis shows, with its ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisTicks {
    pub lo: f64,
    pub hi: f64,
    pub step: f64,
    pub ticks: Vec<f64>,
}

/// The nice step (1, 2 or 5 x 10^k) that cuts `span` into about `target` intervals.
pub fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    if !(raw > 0.0 && raw.is_finite()) {
        return 1.0;
    }
    let power = 10f64.powi(raw.log10().floor() as i32);
    let fraction = raw / power;
    let nice = if fraction < 1.5 {
        1.0
    } else if fraction < 3.5 {
        2.0
    } else if fraction < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * power
}

/// The finite extent of `values`, or None when there is none.
pub fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// A range widened where needed so it is never empty: a single value gets a unit (or 10%)
/// either side.
fn widened(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        // Only a malformed report gets here (a NaN bin width): show something, not "NaN".
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - pad, hi + pad)
    }
}

/// Ticks for data in [lo, hi], the range grown outwards to the ticks either side (for value
/// axes: the curve never touches the frame at a label-less point).
pub fn rounded_out(lo: f64, hi: f64, target: usize) -> AxisTicks {
    let (lo, hi) = widened(lo, hi);
    let step = nice_step(hi - lo, target);
    let lo = (lo / step).floor() * step;
    let hi = (hi / step).ceil() * step;
    AxisTicks {
        lo,
        hi,
        step,
        ticks: ticks_between(lo, hi, step),
    }
}

/// Ticks inside [lo, hi], the range kept as it is (for a time axis that should span exactly
/// the measured bins).
pub fn inside(lo: f64, hi: f64, target: usize) -> AxisTicks {
    let (lo, hi) = widened(lo, hi);
    let step = nice_step(hi - lo, target);
    AxisTicks {
        lo,
        hi,
        step,
        ticks: ticks_between(lo, hi, step),
    }
}

/// Multiples of `step` in [lo, hi] (with a rounding tolerance), snapped so 0.30000000000000004
/// is 0.3.
fn ticks_between(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let tolerance = step * 1e-9;
    let first = ((lo - tolerance) / step).ceil() as i64;
    let last = ((hi + tolerance) / step).floor() as i64;
    // A runaway count (a span of 1e300 with step 1) cannot happen with a nice step, but a
    // bound keeps a malformed input from allocating without end.
    (first..=last.min(first + 1000))
        .map(|k| k as f64 * step)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(nice_step(10.0, 5), 2.0);
        assert_eq!(nice_step(1.0, 4), 0.2);
        assert_eq!(nice_step(7.0, 5), 1.0);
        assert!((nice_step(3.3e-9, 5) - 5e-10).abs() < 1e-24);
        assert_eq!(nice_step(0.0, 5), 1.0);
    }

    #[test]
    fn a_value_range_grows_to_the_ticks_either_side() {
        let t = rounded_out(0.3, 9.2, 5);
        assert_eq!((t.lo, t.hi, t.step), (0.0, 10.0, 2.0));
        assert_eq!(t.ticks, vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
    }

    #[test]
    fn a_time_range_keeps_its_ends_and_ticks_fall_inside() {
        let t = inside(1.3, 9.2, 5);
        assert_eq!((t.lo, t.hi), (1.3, 9.2));
        assert_eq!(t.ticks, vec![2.0, 4.0, 6.0, 8.0]);
    }

    #[test]
    fn a_flat_range_is_widened_and_the_extent_skips_non_finite_values() {
        let t = rounded_out(5.0, 5.0, 4);
        assert!(t.lo < 5.0 && t.hi > 5.0);
        assert_eq!(
            extent([f64::NAN, 2.0, -1.0, f64::INFINITY]),
            Some((-1.0, 2.0))
        );
        assert_eq!(extent([f64::NAN]), None);
        let t = inside(f64::NAN, f64::INFINITY, 4);
        assert_eq!((t.lo, t.hi), (0.0, 1.0));
    }
}
