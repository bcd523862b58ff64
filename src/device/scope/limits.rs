//! What each dialect's instrument can be set to: the time base, volts per division, memory
//! depth, sample rate and averaging its data sheet and programming guide give, and the steps it
//! rounds a setting to. The drivers refuse a request outside these before sending anything,
//! naming the limit; the mock scopes (which stand for the same instruments) round and clamp to
//! them as the real ones do.
//!
//! Sources (December 2026): the DS1054Z figures are the ones libsigrok's rigol-ds driver tables
//! (5 ns/div fastest on the DS1054Z, 50 s/div slowest on the DS1000Z series, 1 mV/div finest,
//! 12 divisions) and the DS1000Z data sheet's 1 GSa/s, 24 Mpts (with the memory option), 10 V/div
//! at a 1X probe; the DS1000Z programming guide's `:ACQuire:AVERages` takes powers of two from 2
//! to 1024. The SDS1000X-E rate and depth (1 GSa/s per ADC; 14 Mpts with one channel of a pair
//! on) are the family's data sheet's as quoted in the element14 community post "Siglent
//! SDS1104X-E oscilloscope performance" (2020) and an SDS1104X-E review (2018-02-21), with
//! 500 uV/div to 10 V/div and 14 divisions. Not found in the references searched, and so marked
//! unconfirmed: the SDS1202X-E's time base range (1 ns/div to 100 s/div here) and average counts
//! (4 to 1024), and the DSOX3024T's (2 ns/div to 50 s/div) and MSO44's (200 ps/div to
//! 1000 s/div) time base ranges, the families' usual figures. InfiniiVision and MSO4 scales are
//! continuously variable from the interface (no 1-2-5 rounding); the DS1000Z and SDS X-E round
//! to 1-2-5 steps unless their fine ("vernier") mode is on, which these drivers do not use.
//!
//! The offset ranges (1X probe, 1 MOhm input) are the families' data sheet figures as their
//! users quote them, not confirmed in a programming guide among the references searched
//! (December 2026), and so marked unconfirmed: DS1000Z +-2 V below 500 mV/div and +-100 V
//! from it; SDS1000X-E +-2 V to 100 mV/div, +-20 V to 1 V/div, +-200 V above; InfiniiVision
//! 3000T +-2 V below 10 mV/div and +-50 V from it; MSO4 +-1 V to 63 mV/div, +-10 V to
//! 999 mV/div, +-100 V above. Other Rigol and Tektronix guides searched (DS2000E, TDS3000)
//! tie the range to the scale in the same banded way.

use super::{Dialect, ScopeError, ScopeSettings};

/// How an instrument rounds a scale it is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Steps {
    /// To the nearest of 1, 2 and 5 times a power of ten.
    OneTwoFive,
    /// Kept as sent (to the instrument's own resolution, three significant digits here).
    Fine,
}

/// How an instrument takes an average count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AverageSteps {
    /// Powers of two from `min` to `max` (DS1000Z).
    PowersOfTwo,
    /// Any whole number from `min` to `max`.
    Any,
}

/// The settable range of one instrument (single channel on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub model: &'static str,
    pub min_seconds_per_div: f64,
    pub max_seconds_per_div: f64,
    pub time_steps: Steps,
    pub min_volts_per_div: f64,
    pub max_volts_per_div: f64,
    pub volt_steps: Steps,
    /// The deepest record.
    pub max_record_points: usize,
    /// The ADC's fastest rate.
    pub max_sample_rate_hz: f64,
    /// Horizontal divisions the screen (and so the record) spans.
    pub divisions: f64,
    pub min_averages: u32,
    pub max_averages: u32,
    pub average_steps: AverageSteps,
    /// The vertical offset's range at a 1X probe and 1 MOhm input, by vertical scale: each
    /// band is (the largest volts per division it covers, the largest |offset| in volts), in
    /// rising order, the last covering the rest.
    pub offset_bands: &'static [(f64, f64)],
}

/// The instrument each dialect's driver is written for.
pub fn limits(dialect: Dialect) -> Limits {
    match dialect {
        Dialect::Rigol => Limits {
            model: "DS1054Z",
            min_seconds_per_div: 5e-9,
            max_seconds_per_div: 50.0,
            time_steps: Steps::OneTwoFive,
            min_volts_per_div: 1e-3,
            max_volts_per_div: 10.0,
            volt_steps: Steps::OneTwoFive,
            max_record_points: 24_000_000,
            max_sample_rate_hz: 1e9,
            divisions: 12.0,
            min_averages: 2,
            max_averages: 1024,
            average_steps: AverageSteps::PowersOfTwo,
            // 1 mV/div to 499 mV/div: +-2 V; 500 mV/div to 10 V/div: +-100 V.
            offset_bands: &[(0.4999, 2.0), (f64::INFINITY, 100.0)],
        },
        Dialect::Siglent => Limits {
            model: "SDS1202X-E",
            min_seconds_per_div: 1e-9,
            max_seconds_per_div: 100.0,
            time_steps: Steps::OneTwoFive,
            min_volts_per_div: 5e-4,
            max_volts_per_div: 10.0,
            volt_steps: Steps::OneTwoFive,
            max_record_points: 14_000_000,
            max_sample_rate_hz: 1e9,
            divisions: 14.0,
            min_averages: 4,
            max_averages: 1024,
            average_steps: AverageSteps::PowersOfTwo,
            // 500 uV/div to 100 mV/div: +-2 V; to 1 V/div: +-20 V; to 10 V/div: +-200 V.
            offset_bands: &[(0.1, 2.0), (1.0, 20.0), (f64::INFINITY, 200.0)],
        },
        Dialect::Keysight => Limits {
            model: "DSOX3024T",
            // Unconfirmed (see the module's note).
            min_seconds_per_div: 2e-9,
            max_seconds_per_div: 50.0,
            time_steps: Steps::Fine,
            min_volts_per_div: 1e-3,
            max_volts_per_div: 5.0,
            volt_steps: Steps::Fine,
            max_record_points: 4_000_000,
            max_sample_rate_hz: 5e9,
            divisions: 10.0,
            min_averages: 2,
            max_averages: 65_536,
            average_steps: AverageSteps::Any,
            // Below 10 mV/div: +-2 V; from 10 mV/div: +-50 V.
            offset_bands: &[(0.00999, 2.0), (f64::INFINITY, 50.0)],
        },
        Dialect::Tektronix => Limits {
            model: "MSO44",
            // Unconfirmed (see the module's note).
            min_seconds_per_div: 2e-10,
            max_seconds_per_div: 1000.0,
            time_steps: Steps::Fine,
            min_volts_per_div: 5e-4,
            max_volts_per_div: 10.0,
            volt_steps: Steps::Fine,
            max_record_points: 31_250_000,
            max_sample_rate_hz: 6.25e9,
            divisions: 10.0,
            min_averages: 2,
            max_averages: 10_240,
            average_steps: AverageSteps::Any,
            // To 63 mV/div: +-1 V; to 999 mV/div: +-10 V; 1 V/div to 10 V/div: +-100 V.
            offset_bands: &[(0.0639, 1.0), (0.999, 10.0), (f64::INFINITY, 100.0)],
        },
    }
}

/// `v` with an SI prefix, as a front panel shows it: `5 ns`, `50 s`, `1 mV`.
pub fn si(v: f64, unit: &str) -> String {
    let prefixes = [
        (1e-12, "p"),
        (1e-9, "n"),
        (1e-6, "u"),
        (1e-3, "m"),
        (1.0, ""),
    ];
    let (scale, prefix) = prefixes
        .iter()
        .rev()
        .find(|(scale, _)| v.abs() >= *scale * (1.0 - 1e-9))
        .copied()
        .unwrap_or((1e-12, "p"));
    let n = v / scale;
    // Three significant digits at most, without trailing zeros.
    let text = format!("{:.3}", n);
    let text = text.trim_end_matches('0').trim_end_matches('.');
    format!("{text} {prefix}{unit}")
}

/// A value's 1-2-5 neighbours, the nearest (in ratio) taken; ties go up.
pub fn nearest_one_two_five(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return v;
    }
    let decade = 10f64.powf(v.log10().floor());
    let candidates = [1.0, 2.0, 5.0, 10.0].map(|m| m * decade);
    let mut best = candidates[0];
    for c in candidates {
        // Compared in ratio, with a hair of slack so an exact step stays itself.
        if (c / v).ln().abs() <= (best / v).ln().abs() + 1e-12 {
            best = c;
        }
    }
    best
}

/// Three significant digits, as the fine scales are kept here.
fn three_digits(v: f64) -> f64 {
    if !(v.is_finite() && v != 0.0) {
        return v;
    }
    let scale = 10f64.powf(v.abs().log10().floor() - 2.0);
    (v / scale).round() * scale
}

impl Limits {
    /// The time base the instrument applies for `seconds_per_div`: its step, within its range.
    pub fn applied_seconds_per_div(&self, seconds_per_div: f64) -> f64 {
        self.step(seconds_per_div, self.time_steps)
            .clamp(self.min_seconds_per_div, self.max_seconds_per_div)
    }

    /// The vertical scale the instrument applies for `volts_per_div`.
    pub fn applied_volts_per_div(&self, volts_per_div: f64) -> f64 {
        self.step(volts_per_div, self.volt_steps)
            .clamp(self.min_volts_per_div, self.max_volts_per_div)
    }

    /// The average count the instrument applies for `count` (1: averaging off).
    pub fn applied_averages(&self, count: u32) -> u32 {
        if count <= 1 {
            return 1;
        }
        let count = count.clamp(self.min_averages, self.max_averages);
        match self.average_steps {
            AverageSteps::PowersOfTwo => count.next_power_of_two().min(self.max_averages),
            AverageSteps::Any => count,
        }
    }

    fn step(&self, v: f64, steps: Steps) -> f64 {
        match steps {
            Steps::OneTwoFive => nearest_one_two_five(v),
            Steps::Fine => three_digits(v),
        }
    }

    /// Points a record over `seconds_per_div` holds with memory depth `depth`: the screen's
    /// span at the fastest rate, if that is fewer than the depth (at least one point).
    pub fn record_points(&self, seconds_per_div: f64, depth: usize) -> usize {
        let span_s = seconds_per_div * self.divisions;
        // A hair of slack: 1 us/div x 10 div x 5 GSa/s is 49 999.99999... in floating point.
        let at_max_rate = (span_s * self.max_sample_rate_hz * (1.0 + 1e-9)).floor();
        let depth = depth.clamp(1, self.max_record_points);
        if at_max_rate.is_finite() && at_max_rate < depth as f64 {
            (at_max_rate as usize).max(1)
        } else {
            depth
        }
    }

    /// The largest |offset| the instrument takes at `volts_per_div` (as it applies that scale).
    pub fn max_offset_v(&self, volts_per_div: f64) -> f64 {
        let applied = self.applied_volts_per_div(volts_per_div);
        self.offset_bands
            .iter()
            .find(|(up_to, _)| applied <= *up_to * (1.0 + 1e-9))
            .or(self.offset_bands.last())
            .map_or(f64::INFINITY, |(_, offset)| *offset)
    }

    /// Refuse what this instrument cannot do, naming the limit, before anything is sent.
    pub fn check(&self, settings: &ScopeSettings) -> Result<(), ScopeError> {
        let model = self.model;
        let t = settings.timebase.seconds_per_div;
        // A hair of slack: 5e-9 written as 0.000000005 must not be refused.
        let (t_lo, t_hi) = (
            self.min_seconds_per_div * (1.0 - 1e-9),
            self.max_seconds_per_div * (1.0 + 1e-9),
        );
        if t < t_lo {
            return Err(ScopeError::BadSetting(format!(
                "--seconds-per-div {t:e}: a {model} is at fastest {}/div",
                si(self.min_seconds_per_div, "s")
            )));
        }
        if t > t_hi {
            return Err(ScopeError::BadSetting(format!(
                "--seconds-per-div {t:e}: a {model} is at most {}/div",
                si(self.max_seconds_per_div, "s")
            )));
        }
        let v = settings.vertical.volts_per_div;
        if v < self.min_volts_per_div * (1.0 - 1e-9) || v > self.max_volts_per_div * (1.0 + 1e-9) {
            return Err(ScopeError::BadSetting(format!(
                "--volts-per-div {v:e}: a {model} offers {} to {}/div",
                si(self.min_volts_per_div, "V"),
                si(self.max_volts_per_div, "V")
            )));
        }
        let offset = settings.vertical.offset_v;
        let max_offset = self.max_offset_v(v);
        if offset.abs() > max_offset * (1.0 + 1e-9) {
            return Err(ScopeError::BadSetting(format!(
                "--offset-v {offset}: a {model} at {}/div offsets at most +-{} (1X probe)",
                si(self.applied_volts_per_div(v), "V"),
                si(max_offset, "V")
            )));
        }
        if settings.averages > self.max_averages {
            return Err(ScopeError::BadSetting(format!(
                "--average {}: a {model} averages at most {} acquisitions",
                settings.averages, self.max_averages
            )));
        }
        if !(1..=4).contains(&settings.channel) || !(1..=4).contains(&settings.trigger.channel) {
            return Err(ScopeError::BadSetting(format!(
                "channel {} / trigger channel {}: a {model} has channels 1 to 4",
                settings.channel, settings.trigger.channel
            )));
        }
        Ok(())
    }

    /// Refuse a memory depth this instrument does not have.
    pub fn check_points(&self, points: usize) -> Result<(), ScopeError> {
        if points == 0 || points > self.max_record_points {
            return Err(ScopeError::BadSetting(format!(
                "--points {points}: a {} records 1 to {} points",
                self.model, self.max_record_points
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_two_five_rounding_takes_the_nearest_step() {
        assert_eq!(nearest_one_two_five(5e-9), 5e-9);
        assert_eq!(nearest_one_two_five(3e-9), 2e-9);
        assert_eq!(nearest_one_two_five(3.3e-9), 5e-9);
        assert_eq!(nearest_one_two_five(7e-3), 5e-3);
        assert_eq!(nearest_one_two_five(8e-3), 1e-2);
        assert_eq!(nearest_one_two_five(1e3), 1e3);
    }

    #[test]
    fn a_ds1054z_refuses_a_time_base_slower_than_fifty_seconds_naming_it() {
        let l = limits(Dialect::Rigol);
        let mut s = ScopeSettings::time_of_flight(1, 1);
        s.timebase.seconds_per_div = 1e3;
        let e = l.check(&s).unwrap_err().to_string();
        assert!(
            e.contains("at most 50 s/div") && e.contains("DS1054Z"),
            "{e}"
        );
        s.timebase.seconds_per_div = 1e-9;
        let e = l.check(&s).unwrap_err().to_string();
        assert!(e.contains("fastest 5 ns/div"), "{e}");
        assert_eq!(si(500e-6, "V"), "500 uV");
        assert_eq!(si(1000.0, "s"), "1000 s");
        s.timebase.seconds_per_div = 50.0;
        l.check(&s).unwrap();
        // Nearest in ratio: 30 s is 1.5 x 20 s and 50 s / 30 s is 1.67; 40 s goes up.
        assert_eq!(l.applied_seconds_per_div(30.0), 20.0);
        assert_eq!(l.applied_seconds_per_div(40.0), 50.0);
        assert_eq!(l.applied_seconds_per_div(400.0), 50.0);
        assert_eq!(l.applied_averages(5), 8);
        assert_eq!(l.applied_averages(5000), 1024);
        assert_eq!(limits(Dialect::Keysight).applied_averages(5), 5);
        assert_eq!(
            limits(Dialect::Keysight).applied_volts_per_div(0.0123456),
            0.0123
        );
    }

    /// An offset inside the band of the scale it goes with, one beyond it, per dialect:
    /// (dialect, volts/div, largest offset, an offset refused, the text naming the limit).
    const OFFSET_CASES: [(Dialect, f64, f64, f64, &str); 8] = [
        (
            Dialect::Rigol,
            0.2,
            2.0,
            2.5,
            "at 200 mV/div offsets at most +-2 V",
        ),
        // 0.45 V/div is applied as 500 mV/div, whose band reaches 100 V.
        (
            Dialect::Rigol,
            0.45,
            100.0,
            101.0,
            "at 500 mV/div offsets at most +-100 V",
        ),
        (
            Dialect::Siglent,
            0.1,
            2.0,
            2.1,
            "at 100 mV/div offsets at most +-2 V",
        ),
        (
            Dialect::Siglent,
            0.5,
            20.0,
            21.0,
            "at 500 mV/div offsets at most +-20 V",
        ),
        (
            Dialect::Keysight,
            0.005,
            2.0,
            3.0,
            "at 5 mV/div offsets at most +-2 V",
        ),
        (
            Dialect::Keysight,
            0.05,
            50.0,
            51.0,
            "at 50 mV/div offsets at most +-50 V",
        ),
        (
            Dialect::Tektronix,
            0.05,
            1.0,
            1.5,
            "at 50 mV/div offsets at most +-1 V",
        ),
        (
            Dialect::Tektronix,
            2.0,
            100.0,
            150.0,
            "at 2 V/div offsets at most +-100 V",
        ),
    ];

    #[test]
    fn each_dialect_refuses_an_offset_beyond_its_scales_band_naming_it() {
        for (dialect, vdiv, largest, refused, text) in OFFSET_CASES {
            let l = limits(dialect);
            let mut s = ScopeSettings::time_of_flight(1, 1);
            s.vertical.volts_per_div = vdiv;
            for offset in [largest, -largest] {
                s.vertical.offset_v = offset;
                l.check(&s)
                    .unwrap_or_else(|e| panic!("{dialect} {vdiv} V/div {offset} V: {e}"));
            }
            s.vertical.offset_v = -refused;
            let e = l.check(&s).unwrap_err().to_string();
            assert!(e.contains(text) && e.contains(l.model), "{dialect}: {e}");
        }
    }

    #[test]
    fn each_dialect_refuses_a_memory_depth_beyond_its_own() {
        for (dialect, deepest) in [
            (Dialect::Rigol, 24_000_000),
            (Dialect::Siglent, 14_000_000),
            (Dialect::Keysight, 4_000_000),
            (Dialect::Tektronix, 31_250_000),
        ] {
            let l = limits(dialect);
            l.check_points(deepest).unwrap();
            let e = l.check_points(deepest + 1).unwrap_err().to_string();
            assert!(
                e.contains(&format!("records 1 to {deepest} points")) && e.contains(l.model),
                "{dialect}: {e}"
            );
            assert!(l.check_points(0).is_err());
        }
    }
}
