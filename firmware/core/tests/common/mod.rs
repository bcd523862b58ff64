//! A simulated board for the core's tests: a pulse output that records each burst it was given
//! and each stop, and works out the laser pulses the hardware would have emitted from those alone
//! (not from the firmware's own bookkeeping), and an interlock the test opens and closes.

#![allow(dead_code)]

use std::cell::{Cell, RefCell};
use std::rc::Rc;

use tprf_firmware_core::{
    BoardInfo, Burst, DEFAULT_LIMITS, Firmware, Interlock, NoSensor, PulseOutput,
};
use tprf_protocol::BoardKind;

/// One laser pulse as the hardware emitted it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pulse {
    /// Rising edge, ns on the firmware's clock.
    pub at: u64,
    pub width: u32,
}

#[derive(Debug, Clone, Copy)]
enum Event {
    Start { burst: Burst, at: u64 },
    Stop { at: u64 },
}

/// What a PIO pulse program would do: run the burst from `start`, stop at once when told.
#[derive(Clone, Default)]
pub struct SimPulser {
    events: Rc<RefCell<Vec<Event>>>,
    /// The board says it is not ready (its own hold-off), when set.
    not_ready: Rc<Cell<bool>>,
}

impl SimPulser {
    /// Every pulse emitted so far, in time order. A burst runs until its count is done, a stop,
    /// or the next start (a PIO program restarted); a pulse whose edge is at or after the stop
    /// never happens.
    pub fn pulses(&self) -> Vec<Pulse> {
        let events = self.events.borrow();
        let mut out = Vec::new();
        for (i, e) in events.iter().enumerate() {
            let Event::Start { burst, at } = *e else {
                continue;
            };
            let cut = events[i + 1..]
                .iter()
                .map(|e| match *e {
                    Event::Start { at, .. } | Event::Stop { at } => at,
                })
                .next()
                .unwrap_or(u64::MAX);
            let first = at + burst.first_pulse_offset_ns as u64;
            for k in 0..burst.pulse.count as u64 {
                let t = first + k * burst.pulse.period_ns as u64;
                if t >= cut {
                    break;
                }
                out.push(Pulse {
                    at: t,
                    width: burst.pulse.width_ns,
                });
            }
        }
        out.sort_by_key(|p| p.at);
        out
    }

    pub fn set_ready(&self, ready: bool) {
        self.not_ready.set(!ready);
    }

    pub fn bursts(&self) -> Vec<(u64, Burst)> {
        self.events
            .borrow()
            .iter()
            .filter_map(|e| match *e {
                Event::Start { burst, at } => Some((at, burst)),
                Event::Stop { .. } => None,
            })
            .collect()
    }
}

impl PulseOutput for SimPulser {
    fn start(&mut self, burst: &Burst, now: u64) {
        self.events.borrow_mut().push(Event::Start {
            burst: *burst,
            at: now,
        });
    }

    fn stop(&mut self, now: u64) {
        self.events.borrow_mut().push(Event::Stop { at: now });
    }

    fn ready(&mut self) -> bool {
        !self.not_ready.get()
    }
}

/// An interlock the test sets; starts closed.
#[derive(Clone)]
pub struct SimInterlock(Rc<Cell<bool>>);

impl SimInterlock {
    pub fn set(&self, closed: bool) {
        self.0.set(closed);
    }

    pub fn get(&self) -> bool {
        self.0.get()
    }
}

impl Interlock for SimInterlock {
    fn is_closed(&mut self) -> bool {
        self.0.get()
    }
}

pub const INFO: BoardInfo = BoardInfo {
    board: BoardKind::Simulated,
    firmware_version: [0, 1, 0],
    serial: 0x5EED,
    limits: DEFAULT_LIMITS,
    sensor_id: 0,
};

pub struct Rig {
    pub fw: Firmware<SimPulser, SimInterlock, NoSensor, 4>,
    pub pulser: SimPulser,
    pub interlock: SimInterlock,
}

/// A pulser board with the default limits, interlock closed, no sensor.
pub fn rig() -> Rig {
    let pulser = SimPulser::default();
    let interlock = SimInterlock(Rc::new(Cell::new(true)));
    let fw = Firmware::new(INFO, pulser.clone(), interlock.clone(), NoSensor);
    Rig {
        fw,
        pulser,
        interlock,
    }
}
