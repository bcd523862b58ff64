//! The cycle counts handed to the RP2040's PIO program, for any burst the safety checks pass:
//! the laser pulse is never longer than asked (and at most one 8 ns cycle shorter), the period
//! never shorter, the first pulse never earlier, and the trigger keeps the laser's period.

use proptest::prelude::*;
use tprf_firmware_core::pulse_timing::{CycleModel, laser_train, trigger_train};
use tprf_firmware_core::safety::{check_pulse, check_trigger, check_trigger_fits};
use tprf_firmware_core::{Burst, DEFAULT_LIMITS};
use tprf_protocol::{PulseConfig, SafetyLimits, TriggerConfig, TriggerMode};

const PIO: CycleModel = CycleModel {
    ns_per_cycle: 8,
    high_overhead: 2,
    low_overhead: 4,
};
const LIMITS: SafetyLimits = SafetyLimits {
    min_width_ns: 16,
    ..DEFAULT_LIMITS
};

fn burst(pulse: PulseConfig, trigger: TriggerConfig) -> Burst {
    let offset = if trigger.mode == TriggerMode::Off {
        0
    } else {
        trigger.lead_ns
    };
    Burst {
        pulse,
        trigger,
        first_pulse_offset_ns: offset,
    }
}

#[test]
fn a_worked_example() {
    // 100 ns every 100 us, 3 pulses, trigger 1 us ahead for 500 ns.
    let p = PulseConfig {
        width_ns: 100,
        period_ns: 100_000,
        count: 3,
    };
    let t = TriggerConfig {
        mode: TriggerMode::EveryPulse,
        lead_ns: 1_000,
        width_ns: 500,
        active_high: true,
    };
    let b = burst(p, t);
    let laser = laser_train(&b, &PIO);
    // 100 ns is 12.5 cycles: 12 (96 ns), counter 10; period 12 500 cycles.
    assert_eq!(
        (laser.delay, laser.count_minus_one, laser.high, laser.low),
        (125, 2, 10, 12_484)
    );
    let trig = trigger_train(&b, &PIO).unwrap();
    assert_eq!(trig.period_cycles(&PIO), 12_500);
    assert_eq!(
        trig.high_cycles(&PIO),
        63,
        "500 ns is 62.5 cycles, rounded to nearest"
    );
    let first = TriggerConfig {
        mode: TriggerMode::FirstPulse,
        ..t
    };
    assert_eq!(
        trigger_train(&burst(p, first), &PIO)
            .unwrap()
            .count_minus_one,
        0
    );
    let off = TriggerConfig {
        mode: TriggerMode::Off,
        ..t
    };
    assert_eq!(trigger_train(&burst(p, off), &PIO), None);
    assert_eq!(laser_train(&burst(p, off), &PIO).delay, 0);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2_000))]
    #[test]
    fn the_hardware_never_exceeds_what_was_checked(
        width_ns in 16u32..=1_000,
        extra_period in prop_oneof![0u32..16, 0u32..100_000, 0u32..2_000_000_000],
        count in 1u32..=1_000_000,
        mode in prop_oneof![Just(TriggerMode::Off), Just(TriggerMode::EveryPulse), Just(TriggerMode::FirstPulse)],
        lead_frac in 0.0f64..1.0,
        trig_width_frac in 0.0f64..1.0,
    ) {
        // Periods from the tightest the limits allow (duty or rate) upwards.
        let period_ns = (width_ns * 1_000).max(10_000).saturating_add(extra_period);
        let span = period_ns.min(1_000_000) as f64;
        let lead_ns = (lead_frac * span) as u32;
        let trig_width_ns = 16 + (trig_width_frac * (span - 16.0)) as u32;
        let p = PulseConfig { width_ns, period_ns, count };
        let t = TriggerConfig { mode, lead_ns, width_ns: trig_width_ns, active_high: true };
        prop_assume!(check_pulse(&p, &LIMITS).is_ok());
        prop_assume!(check_trigger(&t, &LIMITS).is_ok() && check_trigger_fits(&t, &p).is_ok());
        let b = burst(p, t);
        let laser = laser_train(&b, &PIO);
        let high_ns = laser.high_cycles(&PIO) * 8;
        let period_ns_made = laser.period_cycles(&PIO) * 8;
        prop_assert!(high_ns <= width_ns as u64, "high {high_ns} ns for {width_ns} asked");
        prop_assert!(high_ns + 8 > width_ns as u64, "high {high_ns} ns more than a cycle short of {width_ns}");
        prop_assert!(period_ns_made >= period_ns as u64);
        prop_assert!(period_ns_made < period_ns as u64 + 8);
        prop_assert!(laser.delay as u64 * 8 >= b.first_pulse_offset_ns as u64);
        prop_assert_eq!(laser.count_minus_one as u64 + 1, count as u64);
        // Duty and rate as made, against the limits.
        prop_assert!(high_ns * 1_000_000 <= LIMITS.max_duty_ppm as u64 * period_ns_made);
        prop_assert!(period_ns_made * LIMITS.max_rate_hz as u64 >= 1_000_000_000);
        if let Some(trig) = trigger_train(&b, &PIO) {
            prop_assert_eq!(trig.period_cycles(&PIO), laser.period_cycles(&PIO));
            prop_assert!(trig.high_cycles(&PIO) < trig.period_cycles(&PIO));
        }
    }
}
