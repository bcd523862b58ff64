//! A simulated pulse output and interlock. The pulser works out the pulses the hardware would
//! have emitted from the bursts and stops it was given, nothing else.

use std::cell::{Cell, RefCell};
use std::rc::Rc;

use tprf_firmware_core::{Burst, Interlock, PulseOutput};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EmittedPulse {
    /// Rising edge, ns on the simulated clock.
    pub at: u64,
    pub width_ns: u32,
}

#[derive(Debug, Clone, Copy)]
enum Event {
    Start(u64, Burst),
    Stop(u64),
}

/// Clones share one record, so a test keeps a handle while the firmware owns the pulser.
#[derive(Clone, Default)]
pub struct SimPulser(Rc<RefCell<Vec<Event>>>);

impl SimPulser {
    /// Every pulse emitted so far, in time order: a burst runs until its count is done or the
    /// next stop or start, whichever comes first; a pulse whose edge is not before that never
    /// happens.
    pub fn pulses(&self) -> Vec<EmittedPulse> {
        let events = self.0.borrow();
        let mut out = Vec::new();
        for (i, e) in events.iter().enumerate() {
            let Event::Start(at, b) = *e else { continue };
            let cut = events[i + 1..]
                .iter()
                .map(|e| match *e {
                    Event::Start(t, _) | Event::Stop(t) => t,
                })
                .next()
                .unwrap_or(u64::MAX);
            let first = at + b.first_pulse_offset_ns as u64;
            for k in 0..b.pulse.count as u64 {
                let t = first + k * b.pulse.period_ns as u64;
                if t >= cut {
                    break;
                }
                out.push(EmittedPulse {
                    at: t,
                    width_ns: b.pulse.width_ns,
                });
            }
        }
        out.sort_by_key(|p| p.at);
        out
    }
}

impl PulseOutput for SimPulser {
    fn start(&mut self, burst: &Burst, now: u64) {
        self.0.borrow_mut().push(Event::Start(now, *burst));
    }

    fn stop(&mut self, now: u64) {
        self.0.borrow_mut().push(Event::Stop(now));
    }
}

/// An interlock a test or the mock rig's user opens and closes; clones share it. Starts closed.
#[derive(Clone)]
pub struct SimInterlock(Rc<Cell<bool>>);

impl Default for SimInterlock {
    fn default() -> Self {
        SimInterlock(Rc::new(Cell::new(true)))
    }
}

impl SimInterlock {
    pub fn set_closed(&self, closed: bool) {
        self.0.set(closed);
    }
}

impl Interlock for SimInterlock {
    fn is_closed(&mut self) -> bool {
        self.0.get()
    }
}
