//! Numbers as a reader wants them: a sensible number of significant digits, SI prefixes for the
//! units that take them (s, m, V), an estimate with its standard error rounded to the error's
//! second significant digit, and tick labels with as many decimals as the tick step needs.

/// Units that read better with an SI prefix (ns rather than 1.2e-9 s).
const PREFIXED_UNITS: [&str; 4] = ["s", "m", "V", "Hz"];

/// (prefix, power of ten), largest first.
const PREFIXES: [(&str, i32); 9] = [
    ("G", 9),
    ("M", 6),
    ("k", 3),
    ("", 0),
    ("m", -3),
    ("µ", -6),
    ("n", -9),
    ("p", -12),
    ("f", -15),
];

/// Whether `unit` takes an SI prefix.
fn takes_prefix(unit: &str) -> bool {
    PREFIXED_UNITS.contains(&unit)
}

/// The prefix and its scale for showing numbers of about `magnitude` in `unit`: the largest
/// prefix that leaves at least 1 before the point, so 3.2e-10 s is 320 ps. Units without
/// prefixes, zero and non-finite magnitudes keep the plain unit. Metres stop at k (nobody
/// wants "Mm" in a lab) but otherwise behave like the rest.
pub fn prefix_for(magnitude: f64, unit: &str) -> (&'static str, f64) {
    let m = magnitude.abs();
    if !takes_prefix(unit) || m == 0.0 || !m.is_finite() {
        return ("", 1.0);
    }
    for (prefix, power) in PREFIXES {
        if unit == "m" && power > 0 {
            continue;
        }
        let scale = 10f64.powi(power);
        // A hair of tolerance so 1e-9 (which is 0.999...e-9 in binary) reads as 1 ns.
        if m >= scale * (1.0 - 1e-9) {
            return (prefix, scale);
        }
    }
    let (prefix, power) = PREFIXES[PREFIXES.len() - 1];
    (prefix, 10f64.powi(power))
}

/// `value` with `digits` significant digits (at least one decimal place dropped when the
/// number is large enough that the digits are all before the point), no exponent between 1e-4
/// and 1e6, an exponent outside. Non-finite values read "n/a" (or "∞"), never "NaN".
pub fn significant(value: f64, digits: usize) -> String {
    if value.is_nan() {
        return "n/a".into();
    }
    if value.is_infinite() {
        return if value > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        };
    }
    if value == 0.0 {
        return "0".into();
    }
    let m = value.abs();
    let digits = digits.max(1);
    if !(1e-4..1e6).contains(&m) {
        return minus(&format!("{:.*e}", digits - 1, value));
    }
    let exponent = m.log10().floor() as i32;
    let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
    minus(&format!("{value:.decimals$}"))
}

/// A typographic minus sign instead of the hyphen Rust writes.
fn minus(s: &str) -> String {
    s.replacen('-', "−", 1)
}

/// A quantity with its unit, prefixed where the unit takes one: "320 ps", "1.25 V",
/// "4213 counts", "0.9981". `digits` significant digits.
pub fn quantity(value: f64, unit: &str, digits: usize) -> String {
    let (prefix, scale) = prefix_for(value, unit);
    let number = significant(value / scale, digits);
    join_unit(&number, prefix, unit)
}

/// A quantity in exactly `unit`, no prefix (a swept distance reads "0.1025 m" like the axis
/// it is plotted on).
pub fn unprefixed(value: f64, unit: &str, digits: usize) -> String {
    join_unit(&significant(value, digits), "", unit)
}

fn join_unit(number: &str, prefix: &str, unit: &str) -> String {
    if unit.is_empty() && prefix.is_empty() {
        number.to_string()
    } else {
        format!("{number} {prefix}{unit}")
    }
}

/// An estimate with one standard error, both rounded to the error's second significant digit
/// and sharing one prefix: "12.34 ± 0.05 ps". A zero or non-finite error leaves the value at
/// four significant digits and says so ("± n/a").
pub fn with_error(value: f64, error: f64, unit: &str) -> String {
    let (prefix, scale) = prefix_for(if value != 0.0 { value } else { error }, unit);
    let (v, e) = (value / scale, error / scale);
    let body = if !e.is_finite() || e <= 0.0 || !v.is_finite() {
        format!("{} ± n/a", significant(v, 4))
    } else {
        let decimals = (1 - e.log10().floor() as i32).max(0) as usize;
        if v.abs().max(e) >= 1e6 || e < 1e-6 {
            format!("{} ± {}", significant(v, 4), significant(e, 2))
        } else {
            minus(&format!("{v:.decimals$} ± {e:.decimals$}"))
        }
    };
    join_unit(&body, prefix, unit)
}

/// A 95% interval "[lo, hi]" in `unit`, at the precision of the standard error `error`.
pub fn interval(ci: [f64; 2], error: f64, unit: &str) -> String {
    let mid = if ci[0].abs() > ci[1].abs() {
        ci[0]
    } else {
        ci[1]
    };
    let (prefix, scale) = prefix_for(mid, unit);
    let e = error / scale;
    let text = |x: f64| {
        let x = x / scale;
        if e.is_finite() && e > 0.0 && x.abs() < 1e6 && e >= 1e-6 {
            let decimals = (1 - e.log10().floor() as i32).max(0) as usize;
            minus(&format!("{x:.decimals$}"))
        } else {
            significant(x, 4)
        }
    };
    join_unit(&format!("[{}, {}]", text(ci[0]), text(ci[1])), prefix, unit)
}

/// A share as a percentage with one decimal: "42.0%".
pub fn percent(share: f64) -> String {
    if share.is_finite() {
        minus(&format!("{:.1}%", share * 100.0))
    } else {
        "n/a".into()
    }
}

/// A tick label: `value` (already divided by the axis's prefix scale) with as many decimals as
/// a tick `step` needs, and k/M suffixes for large unprefixed numbers (counts).
pub fn tick_label(value: f64, step: f64) -> String {
    let m = value.abs().max(step.abs());
    if m >= 1e4 {
        let (suffix, scale) = if m >= 1e6 { ("M", 1e6) } else { ("k", 1e3) };
        return format!("{}{suffix}", tick_label(value / scale, step / scale));
    }
    let decimals = if step > 0.0 && step.is_finite() {
        (-(step.log10() + 1e-9).floor()).max(0.0) as usize
    } else {
        0
    };
    // Rounding can leave "-0.0" for a tick at zero.
    let v = if value.abs() < step * 1e-6 {
        0.0
    } else {
        value
    };
    minus(&format!("{v:.decimals$}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_take_the_prefix_that_leaves_a_digit_before_the_point() {
        assert_eq!(quantity(3.2e-10, "s", 3), "320 ps");
        assert_eq!(quantity(1e-9, "s", 3), "1.00 ns");
        assert_eq!(quantity(0.2, "m", 3), "200 mm");
        assert_eq!(quantity(1500.0, "m", 3), "1500 m");
        assert_eq!(quantity(4213.0, "counts", 3), "4213 counts");
        assert_eq!(quantity(0.99812, "", 4), "0.9981");
        assert_eq!(quantity(f64::NAN, "V", 3), "n/a V");
        assert_eq!(unprefixed(0.1025, "m", 4), "0.1025 m");
    }

    #[test]
    fn significant_digits_switch_to_an_exponent_far_from_one() {
        assert_eq!(significant(123.456, 4), "123.5");
        assert_eq!(significant(0.001234, 2), "0.0012");
        assert_eq!(significant(-2.5e-7, 2), "−2.5e-7");
        assert_eq!(significant(3.0e7, 3), "3.00e7");
        assert_eq!(significant(0.0, 3), "0");
    }

    #[test]
    fn an_estimate_is_rounded_at_its_errors_second_digit() {
        assert_eq!(with_error(12.3456, 0.0523, "ps"), "12.346 ± 0.052 ps");
        assert_eq!(with_error(1.2346e-11, 5.23e-14, "s"), "12.346 ± 0.052 ps");
        assert_eq!(with_error(1.01, 0.0, ""), "1.010 ± n/a");
        assert_eq!(with_error(-0.5, 0.25, ""), "−0.50 ± 0.25");
        assert_eq!(with_error(4213.7, 35.2, "counts"), "4214 ± 35 counts");
        assert_eq!(interval([0.9, 1.1], 0.05, ""), "[0.900, 1.100]");
    }

    #[test]
    fn tick_labels_have_the_decimals_of_their_step() {
        assert_eq!(tick_label(0.5, 0.5), "0.5");
        assert_eq!(tick_label(2.0, 1.0), "2");
        assert_eq!(tick_label(0.25, 0.05), "0.25");
        assert_eq!(tick_label(-1e-17, 0.2), "0.0");
        assert_eq!(tick_label(20000.0, 5000.0), "20k");
        assert_eq!(tick_label(2.5e6, 5e5), "2.5M");
        assert_eq!(percent(0.42), "42.0%");
    }
}
