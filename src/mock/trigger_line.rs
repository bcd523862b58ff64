//! The wire from a mock rig's trigger output to a mock scope's trigger input: the rig publishes
//! how many trigger edges its pulser has made, and a scope armed for a single shot triggers on
//! the first edge after it was armed. Without a wire a mock scope triggers by itself, as if a
//! free-running pulser lit its scene; with one, no pulse fired means no record.

use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// Clones share one wire.
#[derive(Clone, Default, Debug)]
pub struct TriggerLine(Arc<(Mutex<u64>, Condvar)>);

impl TriggerLine {
    pub fn new() -> TriggerLine {
        TriggerLine::default()
    }

    /// The edges made so far (the count only grows; a smaller count is ignored).
    pub fn publish(&self, edges: u64) {
        let (count, changed) = &*self.0;
        let mut count = count.lock().unwrap_or_else(|p| p.into_inner());
        if edges > *count {
            *count = edges;
            changed.notify_all();
        }
    }

    /// Edges made so far.
    pub fn edges(&self) -> u64 {
        *self.0.0.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Wait up to `timeout` for the count to pass `seen`; whether it did.
    pub fn wait_beyond(&self, seen: u64, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        let (count, changed) = &*self.0;
        let mut count = count.lock().unwrap_or_else(|p| p.into_inner());
        while *count <= seen {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            count = changed
                .wait_timeout(count, left)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_waiting_scope_sees_an_edge_published_from_another_thread() {
        let line = TriggerLine::new();
        let rig = line.clone();
        let t = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(30));
            rig.publish(1);
        });
        assert!(line.wait_beyond(0, Duration::from_secs(5)));
        t.join().unwrap();
        assert_eq!(line.edges(), 1);
        // Nothing more comes: the wait gives up at its timeout.
        assert!(!line.wait_beyond(1, Duration::from_millis(20)));
        // A stale, smaller count never moves it back.
        line.publish(0);
        assert_eq!(line.edges(), 1);
    }
}
