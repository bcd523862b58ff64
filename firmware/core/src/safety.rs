//! Laser safety limits and the checks every pulse configuration and burst passes before the
//! hardware sees it. The limits are the firmware's, fixed at build time; the host can read them
//! (Identify) but not change them.

use tprf_protocol::{ErrorCode, PulseConfig, SafetyLimits, TriggerConfig, TriggerMode};

/// The limits this firmware is built with (firmware/README.md explains each; change them here
/// for a different laser, never from the host).
pub const DEFAULT_LIMITS: SafetyLimits = SafetyLimits {
    // 0.1 %: a pulsed laser diode driver rated for short pulses at low duty.
    max_duty_ppm: 1_000,
    // One pulse per 10 us at most.
    max_rate_hz: 100_000,
    // One PIO cycle at 125 MHz.
    min_width_ns: 8,
    max_width_ns: 1_000,
    max_count: 1_000_000,
    heartbeat_timeout_ms: 2_000,
};

const NS_PER_S: u64 = 1_000_000_000;

/// The shortest period the rate limit allows, in ns (rounded up).
pub fn min_period_ns(limits: &SafetyLimits) -> u64 {
    NS_PER_S.div_ceil(limits.max_rate_hz.max(1) as u64)
}

/// Whether a pulse of `width_ns` followed by another `gap_ns` later keeps within the duty limit.
pub fn duty_ok(limits: &SafetyLimits, width_ns: u64, gap_ns: u64) -> bool {
    width_ns * 1_000_000 <= limits.max_duty_ppm as u64 * gap_ns
}

/// Checks a pulse configuration against the limits: the first violated limit, if any.
pub fn check_pulse(p: &PulseConfig, limits: &SafetyLimits) -> Result<(), ErrorCode> {
    if p.width_ns < limits.min_width_ns || p.width_ns > limits.max_width_ns {
        return Err(ErrorCode::PulseWidthOutOfRange);
    }
    if p.count == 0 || p.count > limits.max_count {
        return Err(ErrorCode::PulseCountOutOfRange);
    }
    if (p.period_ns as u64) < min_period_ns(limits) {
        return Err(ErrorCode::RateTooHigh);
    }
    if !duty_ok(limits, p.width_ns as u64, p.period_ns as u64) {
        return Err(ErrorCode::DutyCycleTooHigh);
    }
    Ok(())
}

/// Longest trigger lead and width the board makes (1 ms; the PIO counter has room for more,
/// a scope trigger needs less).
pub const MAX_TRIGGER_NS: u32 = 1_000_000;

/// Checks a trigger configuration on its own (its fit with the pulse period is checked at fire).
pub fn check_trigger(t: &TriggerConfig, limits: &SafetyLimits) -> Result<(), ErrorCode> {
    if t.mode == TriggerMode::Off {
        return Ok(());
    }
    if t.lead_ns > MAX_TRIGGER_NS || t.width_ns > MAX_TRIGGER_NS || t.width_ns < limits.min_width_ns
    {
        return Err(ErrorCode::TriggerOutOfRange);
    }
    Ok(())
}

/// Checks that a trigger before every pulse fits within the pulse period.
pub fn check_trigger_fits(t: &TriggerConfig, p: &PulseConfig) -> Result<(), ErrorCode> {
    if t.mode == TriggerMode::EveryPulse && (t.lead_ns >= p.period_ns || t.width_ns > p.period_ns) {
        return Err(ErrorCode::TriggerOutOfRange);
    }
    Ok(())
}
