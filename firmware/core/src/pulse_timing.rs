//! From a checked burst (in ns) to the cycle counts of a counter-driven pulse-train program, such as
//! the RP2040 board's PIO program: a start delay, then `count` periods of a high phase and a low
//! phase, each with a fixed number of instruction cycles around its counted loop. The rounding
//! always goes the safe way: a laser pulse is never longer than asked, a period never shorter and
//! the first pulse never earlier, so the duty and rate the hardware makes stay at or under what
//! the safety checks passed.

use tprf_protocol::TriggerMode;

use crate::hal::Burst;

/// How a pulse-train program spends its cycles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleModel {
    /// Length of one cycle (8 ns for a 125 MHz PIO clock).
    pub ns_per_cycle: u32,
    /// Cycles of a high phase besides its counter value.
    pub high_overhead: u32,
    /// Cycles of a low phase besides its counter value.
    pub low_overhead: u32,
}

impl CycleModel {
    /// The shortest high phase the program makes, in ns (counter 0).
    pub const fn min_high_ns(&self) -> u32 {
        self.high_overhead * self.ns_per_cycle
    }
}

/// The four words one state machine takes for a burst.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Train {
    /// Extra cycles before the first rising edge (same fixed start latency on every machine).
    pub delay: u32,
    /// Pulses minus one (the program loops while its counter is non-zero).
    pub count_minus_one: u32,
    /// High-phase counter: the output is high for `high + high_overhead` cycles.
    pub high: u32,
    /// Low-phase counter: the period is `high + low + high_overhead + low_overhead` cycles.
    pub low: u32,
}

impl Train {
    pub fn high_cycles(&self, m: &CycleModel) -> u64 {
        (self.high + m.high_overhead) as u64
    }

    pub fn period_cycles(&self, m: &CycleModel) -> u64 {
        (self.high + self.low + m.high_overhead + m.low_overhead) as u64
    }
}

/// The laser output's train: width rounded down to whole cycles (never below the program's
/// minimum, which the board's `min_width_ns` limit keeps above), period rounded up, first pulse
/// delayed by the trigger lead rounded up.
pub fn laser_train(burst: &Burst, m: &CycleModel) -> Train {
    let p = &burst.pulse;
    let width = (p.width_ns / m.ns_per_cycle).max(m.high_overhead);
    let period = p.period_ns.div_ceil(m.ns_per_cycle);
    Train {
        delay: burst.first_pulse_offset_ns.div_ceil(m.ns_per_cycle),
        count_minus_one: p.count.saturating_sub(1),
        high: width - m.high_overhead,
        // A period too short for the program's overhead comes out longer, never shorter.
        low: period.saturating_sub(width + m.low_overhead),
    }
}

/// The trigger output's train, started in the same cycle as the laser's: it rises `lead` before
/// each laser pulse (or only the first) and lasts its width (rounded to the nearest cycle, within
/// what the program can make in one laser period). `None` when the trigger is off.
pub fn trigger_train(burst: &Burst, m: &CycleModel) -> Option<Train> {
    let t = &burst.trigger;
    let laser = laser_train(burst, m);
    let count_minus_one = match t.mode {
        TriggerMode::Off => return None,
        TriggerMode::EveryPulse => laser.count_minus_one,
        TriggerMode::FirstPulse => 0,
    };
    let period = laser.period_cycles(m) as u32;
    let width = ((t.width_ns + m.ns_per_cycle / 2) / m.ns_per_cycle)
        .clamp(m.high_overhead, period - m.low_overhead);
    Some(Train {
        delay: 0,
        count_minus_one,
        high: width - m.high_overhead,
        low: period - width - m.low_overhead,
    })
}
