//! A simulated pulse output and interlock. The pulser works out the pulses the hardware would
//! have emitted from the bursts and stops it was given, nothing else.

use std::cell::{Cell, RefCell};
use std::rc::Rc;

use tprf_firmware_core::{Burst, Interlock, PulseOutput};
use tprf_protocol::TriggerMode;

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

/// When the burst started by event `i` is cut short: the next start or stop, if any.
fn cut_after(events: &[Event], i: usize) -> u64 {
    events[i + 1..]
        .iter()
        .map(|e| match *e {
            Event::Start(t, _) | Event::Stop(t) => t,
        })
        .next()
        .unwrap_or(u64::MAX)
}

/// What the pulser was told, and counts kept as it goes so that the mock rig's main loop,
/// which asks after every pass, does not rescan a long run's every burst.
#[derive(Default)]
struct Record {
    events: Vec<Event>,
    bursts: u64,
    /// The leading events whose trigger edges are all out and final (each burst among them
    /// followed by another event, so its cut is known, and its last edge at or before `at`),
    /// and their edges.
    settled_events: usize,
    settled_edges: u64,
    settled_at: u64,
}

/// A burst's trigger edges: how many it makes (pulses cut by the next event never had theirs)
/// and how many of those are at or before `t`. Edge `k` is at the burst's start plus `k`
/// periods (it leads its pulse by the first-pulse offset).
fn burst_edges(at: u64, b: &Burst, cut: u64, t: u64) -> (u64, u64) {
    let period = b.pulse.period_ns.max(1) as u64;
    let first = at + b.first_pulse_offset_ns as u64;
    // Pulses whose start (`first + k * period`) falls before the cut.
    let made = if first >= cut {
        0
    } else {
        ((cut - first).div_ceil(period)).min(b.pulse.count as u64)
    };
    let announced = match b.trigger.mode {
        TriggerMode::Off => 0,
        TriggerMode::FirstPulse => made.min(1),
        TriggerMode::EveryPulse => made,
    };
    let out = if announced == 0 || t < at {
        0
    } else {
        ((t - at) / period + 1).min(announced)
    };
    (announced, out)
}

/// Clones share one record, so a test keeps a handle while the firmware owns the pulser.
#[derive(Clone, Default)]
pub struct SimPulser(Rc<RefCell<Record>>);

impl SimPulser {
    /// Every pulse emitted so far, in time order: a burst runs until its count is done or the
    /// next stop or start, whichever comes first; a pulse whose edge is not before that never
    /// happens.
    pub fn pulses(&self) -> Vec<EmittedPulse> {
        let record = self.0.borrow();
        let events = &record.events;
        let mut out = Vec::new();
        for (i, e) in events.iter().enumerate() {
            let Event::Start(at, b) = *e else { continue };
            let cut = cut_after(events, i);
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

    /// Bursts started so far (each Fire the firmware carried out).
    pub fn bursts(&self) -> u64 {
        self.0.borrow().bursts
    }

    /// Rising edges of the trigger output at or before `t` (ns on the simulated clock): the
    /// line a scope's trigger input is wired to. A trigger edge leads the laser pulse it
    /// announces by the trigger's lead, which is the burst's first-pulse offset, so edge `k`
    /// of a burst is at its start plus `k` periods; a pulse cut off by a stop or a later start
    /// never had its edge either. Counted, not listed: a burst may hold a million pulses.
    /// Asked at ever later times (as the rig's loop does), each call looks only at the bursts
    /// not yet settled; an earlier time is counted from the start.
    pub fn trigger_edges_until(&self, t: u64) -> u64 {
        let mut record = self.0.borrow_mut();
        let r = &mut *record;
        let resume = t >= r.settled_at;
        let (mut i, mut edges) = if resume {
            (r.settled_events, r.settled_edges)
        } else {
            (0, 0)
        };
        let mut settling = resume;
        while i < r.events.len() {
            if let Event::Start(at, b) = r.events[i] {
                let cut = cut_after(&r.events, i);
                let (announced, out) = burst_edges(at, &b, cut, t);
                edges += out;
                settling &= cut != u64::MAX && out == announced;
            }
            i += 1;
            if settling {
                (r.settled_events, r.settled_edges, r.settled_at) = (i, edges, t);
            }
        }
        edges
    }
}

impl PulseOutput for SimPulser {
    fn start(&mut self, burst: &Burst, now: u64) {
        let mut r = self.0.borrow_mut();
        r.events.push(Event::Start(now, *burst));
        r.bursts += 1;
    }

    fn stop(&mut self, now: u64) {
        self.0.borrow_mut().events.push(Event::Stop(now));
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

#[cfg(test)]
mod tests {
    use super::*;
    use tprf_protocol::{PulseConfig, TriggerConfig};

    fn burst(mode: TriggerMode) -> Burst {
        Burst {
            pulse: PulseConfig {
                width_ns: 10,
                period_ns: 1_000,
                count: 5,
            },
            trigger: TriggerConfig {
                mode,
                lead_ns: 200,
                width_ns: 100,
                active_high: true,
            },
            first_pulse_offset_ns: 200,
        }
    }

    #[test]
    fn every_pulse_edges_lead_their_pulses_by_the_offset() {
        let mut p = SimPulser::default();
        p.start(&burst(TriggerMode::EveryPulse), 10_000);
        // Edges at 10 000, 11 000, ..., 14 000 (pulses 200 ns later).
        assert_eq!(p.trigger_edges_until(9_999), 0);
        assert_eq!(p.trigger_edges_until(10_000), 1);
        assert_eq!(p.trigger_edges_until(12_500), 3);
        assert_eq!(p.trigger_edges_until(u64::MAX / 2), 5);
        assert_eq!(p.pulses().len(), 5);
        assert_eq!(p.bursts(), 1);
    }

    #[test]
    fn a_stop_cuts_the_edges_of_pulses_that_never_happen() {
        let mut p = SimPulser::default();
        p.start(&burst(TriggerMode::EveryPulse), 10_000);
        // Pulses at 10 200 and 11 200 happen, 12 200 does not.
        p.stop(11_500);
        assert_eq!(p.pulses().len(), 2);
        assert_eq!(p.trigger_edges_until(u64::MAX / 2), 2);
    }

    #[test]
    fn edges_counted_as_time_goes_on_match_the_pulses_made() {
        // Forty bursts, every third cut by a stop; asked at rising times (the rig's loop, which
        // settles the past bursts) and then at earlier ones (counted from the start), every
        // count equals the pulses made whose edge (200 ns before the pulse) is out by then.
        let mut p = SimPulser::default();
        for n in 0..40u64 {
            p.start(&burst(TriggerMode::EveryPulse), n * 10_000);
            if n % 3 == 0 {
                p.stop(n * 10_000 + 1_500);
            }
        }
        let pulses = p.pulses();
        let expected = |t: u64| pulses.iter().filter(|q| q.at - 200 <= t).count() as u64;
        let times: Vec<u64> = (0..450).map(|k| k * 997).collect();
        for &t in &times {
            assert_eq!(p.trigger_edges_until(t), expected(t), "rising, t = {t}");
        }
        for &t in times.iter().rev() {
            assert_eq!(p.trigger_edges_until(t), expected(t), "falling, t = {t}");
        }
        assert_eq!(p.bursts(), 40);
    }

    #[test]
    fn first_pulse_and_off_modes() {
        let mut p = SimPulser::default();
        p.start(&burst(TriggerMode::FirstPulse), 0);
        p.start(&burst(TriggerMode::Off), 100_000);
        p.start(&burst(TriggerMode::FirstPulse), 200_000);
        assert_eq!(p.trigger_edges_until(150_000), 1);
        assert_eq!(p.trigger_edges_until(199_999), 1);
        assert_eq!(p.trigger_edges_until(200_000), 2);
        assert_eq!(p.bursts(), 3);
    }
}
