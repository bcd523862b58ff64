//! The one simulated clock every part of a simulated board reads, and the delay the TMF882x
//! driver waits on (which advances it).

use std::cell::Cell;
use std::rc::Rc;

/// Nanoseconds since the simulated board started; clones share the same time.
#[derive(Clone, Default)]
pub struct SimClock(Rc<Cell<u64>>);

impl SimClock {
    pub fn now(&self) -> u64 {
        self.0.get()
    }

    pub fn advance(&self, ns: u64) {
        self.0.set(self.0.get() + ns);
    }
}

/// `embedded_hal` delay that moves the simulated clock instead of waiting.
pub struct SimDelay(pub SimClock);

impl embedded_hal::delay::DelayNs for SimDelay {
    fn delay_ns(&mut self, ns: u32) {
        self.0.advance(ns as u64);
    }
}
