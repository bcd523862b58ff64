//! The pulse sequencer: hands checked bursts to the pulse output, knows when each burst ends,
//! and holds the next burst off until the rate and duty limits allow it after the last pulse
//! of the previous one, so repeated Fire requests cannot exceed the limits either.

use tprf_protocol::{ErrorCode, SafetyLimits};

use crate::Instant;
use crate::hal::{Burst, PulseOutput};
use crate::safety::{duty_ok, min_period_ns};

#[derive(Debug, Clone, Copy)]
struct Running {
    start: Instant,
    burst: Burst,
}

impl Running {
    fn first_pulse(&self) -> Instant {
        self.start + self.burst.first_pulse_offset_ns as u64
    }

    fn pulse_at(&self, k: u64) -> Instant {
        self.first_pulse() + k * self.burst.pulse.period_ns as u64
    }

    /// Pulses that start before `t`.
    fn started_before(&self, t: Instant) -> u64 {
        let first = self.first_pulse();
        if t <= first {
            return 0;
        }
        let period = self.burst.pulse.period_ns.max(1) as u64;
        (t - first)
            .div_ceil(period)
            .min(self.burst.pulse.count as u64)
    }

    /// When the last pulse of the burst has ended.
    fn end(&self) -> Instant {
        self.pulse_at(self.burst.pulse.count.saturating_sub(1) as u64)
            + self.burst.pulse.width_ns as u64
    }
}

#[derive(Debug, Default)]
pub struct Sequencer {
    running: Option<Running>,
    /// Start time and width of the last pulse emitted, for the hold-off of the next burst.
    last_pulse: Option<(Instant, u32)>,
    pulses_fired: u64,
}

impl Sequencer {
    pub const fn new() -> Self {
        Sequencer {
            running: None,
            last_pulse: None,
            pulses_fired: 0,
        }
    }

    pub fn is_running(&self) -> bool {
        self.running.is_some()
    }

    pub fn pulses_fired(&self) -> u64 {
        self.pulses_fired
    }

    /// Books a burst that has run to its end by `now`.
    pub fn update(&mut self, now: Instant) {
        if let Some(r) = self.running {
            if now >= r.end() {
                self.finish(&r, r.burst.pulse.count as u64);
            }
        }
    }

    fn finish(&mut self, r: &Running, pulses: u64) {
        self.pulses_fired += pulses;
        if pulses > 0 {
            self.last_pulse = Some((r.pulse_at(pulses - 1), r.burst.pulse.width_ns));
        }
        self.running = None;
    }

    /// Starts `burst` at `now` if no burst runs and the previous pulse is far enough back.
    /// The burst itself must already have passed [`crate::safety::check_pulse`].
    pub fn fire(
        &mut self,
        burst: Burst,
        now: Instant,
        limits: &SafetyLimits,
        out: &mut impl PulseOutput,
    ) -> Result<(), ErrorCode> {
        self.update(now);
        if self.running.is_some() {
            return Err(ErrorCode::Busy);
        }
        let first = now + burst.first_pulse_offset_ns as u64;
        if let Some((t, width)) = self.last_pulse {
            let gap = first.saturating_sub(t);
            if gap < min_period_ns(limits) {
                return Err(ErrorCode::RateTooHigh);
            }
            if !duty_ok(limits, width as u64, gap) {
                return Err(ErrorCode::DutyCycleTooHigh);
            }
        }
        // The core's own hold-off passed; the hardware's, on its own clock, must too.
        if !out.ready() {
            return Err(ErrorCode::Busy);
        }
        out.start(&burst, now);
        self.running = Some(Running { start: now, burst });
        Ok(())
    }

    /// Stops the output at once; pulses that had not started by `now` never happen.
    pub fn stop(&mut self, now: Instant, out: &mut impl PulseOutput) {
        out.stop(now);
        if let Some(r) = self.running {
            let n = r.started_before(now);
            self.finish(&r, n);
        }
    }
}
