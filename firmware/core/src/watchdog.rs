//! The host watchdog: while armed, the firmware needs a valid request at least every
//! `heartbeat_timeout_ms`; a host that crashed or was unplugged leaves the laser disarmed.

use crate::Instant;

#[derive(Debug)]
pub struct Watchdog {
    timeout_ns: u64,
    last_fed: Instant,
}

impl Watchdog {
    pub const fn new(timeout_ms: u32) -> Self {
        Watchdog {
            timeout_ns: timeout_ms as u64 * 1_000_000,
            last_fed: 0,
        }
    }

    pub fn feed(&mut self, now: Instant) {
        self.last_fed = now;
    }

    pub fn expired(&self, now: Instant) -> bool {
        now.saturating_sub(self.last_fed) > self.timeout_ns
    }
}
