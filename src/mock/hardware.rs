//! What each mock dialect's real instrument can do: its fastest sample rate, deepest memory,
//! finest vertical scale, screen divisions, and the noise of its input as a function of the
//! vertical scale. The mock samples and reports records the real instrument could have made.
//!
//! Every vendor's manual states the same rule: the record spans the screen, so
//! memory depth = sample rate x time per division x divisions, the rate never above the ADC's
//! maximum. A deep memory setting at a fast time base therefore gives fewer points, not a
//! faster rate (the DS1000Z User's Guide, "Memory Depth"; the InfiniiVision 3000T User's Guide,
//! "Memory Depth and Sample Rate").

use crate::capture::ScopeNoise;
use crate::device::scope::Dialect;
use crate::device::scope::limits::{Limits, limits};

/// The instrument one dialect's mock stands for: its settable range (the driver's
/// [`Limits`], one table of facts for both) and how many points its screen readout has.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hardware {
    pub model: &'static str,
    /// The ADC's fastest rate with one channel on.
    pub max_sample_rate_hz: f64,
    /// The deepest record with one channel on.
    pub max_record_points: usize,
    pub min_volts_per_div: f64,
    pub max_volts_per_div: f64,
    /// Horizontal divisions the screen (and so the record) spans.
    pub divisions: f64,
    pub limits: Limits,
    /// Points of a screen readout (`:WAV:MODE NORM` on a DS1000Z: 1200, 100 per division, as
    /// its programming guide's `:WAVeform:XINCrement` says; libsigrok's table agrees).
    pub screen_points: usize,
}

/// The figures are [`limits`]'s: DS1054Z 1 GSa/s and 24 Mpts (with the memory option; 12 Mpts
/// without), 1 mV/div to 10 V/div, 12 divisions; SDS1202X-E 1 GSa/s, 14 Mpts, 500 uV/div to
/// 10 V/div, 14 divisions; DSOX3024T 5 GSa/s (two channels interleaved), 4 Mpts, 1 mV/div to
/// 5 V/div, 10 divisions; MSO44 6.25 GSa/s, 31.25 Mpts (standard record), 500 uV/div to
/// 10 V/div, 10 divisions (the sources and what is unconfirmed are listed there).
pub fn hardware(dialect: Dialect) -> Hardware {
    let l = limits(dialect);
    Hardware {
        model: l.model,
        max_sample_rate_hz: l.max_sample_rate_hz,
        max_record_points: l.max_record_points,
        min_volts_per_div: l.min_volts_per_div,
        max_volts_per_div: l.max_volts_per_div,
        divisions: l.divisions,
        limits: l,
        screen_points: match dialect {
            Dialect::Rigol => 1200,
            // The others' screen readouts are not modelled: their data queries read the record.
            _ => l.max_record_points,
        },
    }
}

impl Hardware {
    /// Points of a record over `seconds_per_div` with memory depth `depth`: the screen's
    /// span at the fastest rate, if that is fewer than the depth (at least one point).
    pub fn record_points(&self, seconds_per_div: f64, depth: usize) -> usize {
        self.limits.record_points(seconds_per_div, depth)
    }

    /// The 1-2-5 scale at which a pulse peaking at `peak_v` spans at most 3 divisions above
    /// the centre line (a real scope's autoscale leaves it room; 4 divisions would be the top
    /// of the screen), within the instrument's range.
    pub fn auto_volts_per_div(&self, peak_v: f64) -> f64 {
        let wanted = (peak_v.abs() / 3.0).max(self.min_volts_per_div);
        if !wanted.is_finite() {
            return self.max_volts_per_div;
        }
        let decade = 10f64.powf(wanted.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .map(|m| m * decade)
            // A hair of slack so that an exact step (1 mV) is not pushed to the next one.
            .find(|s| *s >= wanted * (1.0 - 1e-9))
            .unwrap_or(10.0 * decade);
        step.clamp(self.min_volts_per_div, self.max_volts_per_div)
    }
}

/// 0.025 division is the `scope-photodiode` preset's scope noise (0.5 mV rms at 20 mV/div)
/// and about 0.6 of a code at 25 codes per division, the order of an 8-bit scope's quiet
/// baseline; the 0.1 mV floor is what 8-bit bench scopes show at 1 mV/div (about 0.1 div).
pub const SCOPE_NOISE: ScopeNoise = ScopeNoise {
    divisions_rms: 0.025,
    floor_v_rms: 1e-4,
};

/// The model behind the numbers the capture manifest records.
impl ScopeNoise {
    /// Volts rms of one acquisition at `volts_per_div`.
    pub fn v_rms(&self, volts_per_div: f64) -> f64 {
        (self.divisions_rms * volts_per_div).hypot(self.floor_v_rms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fast_time_base_gives_fewer_points_never_a_faster_rate() {
        let rigol = hardware(Dialect::Rigol);
        // 5 ns/div over 12 divisions at 1 GSa/s: 60 points, whatever the depth asked.
        assert_eq!(rigol.record_points(5e-9, 10_000), 60);
        // 1 ms/div: 12 ms at 1 GSa/s would be 12 M points; a 1 M depth gives 1 M at 83 MSa/s.
        assert_eq!(rigol.record_points(1e-3, 1_000_000), 1_000_000);
        assert_eq!(rigol.record_points(1e-3, 100_000_000), 12_000_000);
        assert_eq!(hardware(Dialect::Keysight).record_points(5e-9, 10_000), 250);
        assert_eq!(
            hardware(Dialect::Keysight).record_points(1e-6, 100_000),
            50_000
        );
        assert_eq!(rigol.record_points(1e-15, 100), 1);
    }

    #[test]
    fn autoscale_picks_a_one_two_five_step_that_keeps_the_pulse_on_screen() {
        let rigol = hardware(Dialect::Rigol);
        assert_eq!(rigol.auto_volts_per_div(1.3e-3), 1e-3);
        assert_eq!(rigol.auto_volts_per_div(0.1), 0.05);
        assert_eq!(rigol.auto_volts_per_div(0.03), 0.01);
        assert_eq!(rigol.auto_volts_per_div(1e3), 10.0);
        assert_eq!(hardware(Dialect::Siglent).auto_volts_per_div(1e-4), 5e-4);
        for peak in [1.3e-3, 0.1, 0.03, 2.0] {
            let v = rigol.auto_volts_per_div(peak);
            assert!(peak / v <= 3.0 + 1e-9, "{peak} at {v}");
        }
    }

    #[test]
    fn noise_follows_the_scale_above_the_floor() {
        assert!((SCOPE_NOISE.v_rms(0.02) - 0.5e-3).abs() < 0.02e-3);
        assert!((SCOPE_NOISE.v_rms(1e-3) - 1e-4).abs() < 0.05e-4);
    }
}
