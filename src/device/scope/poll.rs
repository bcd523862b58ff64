//! Waiting for an acquisition by polling a status query until it says done or a deadline passes.

use super::ScopeError;
use crate::device::scpi::ScpiPort;
use crate::device::transport::Transport;
use std::time::{Duration, Instant};

/// What one status reply means.
pub(crate) enum Status {
    Done,
    Waiting,
    Failed,
}

/// Poll `query` every few milliseconds until `classify` says done; fail after `timeout`.
pub(crate) fn poll_until_done<T: Transport>(
    port: &mut ScpiPort<T>,
    query: &str,
    timeout: Duration,
    classify: impl Fn(&str) -> Status,
) -> Result<(), ScopeError> {
    let started = Instant::now();
    let mut pause = Duration::from_millis(1);
    loop {
        let reply = port.query(query)?;
        match classify(reply.trim()) {
            Status::Done => return Ok(()),
            Status::Failed => {
                return Err(ScopeError::AcquisitionFailed {
                    device: port.describe(),
                    status: reply,
                });
            }
            Status::Waiting => {}
        }
        if started.elapsed() >= timeout {
            return Err(ScopeError::TriggerTimeout {
                device: port.describe(),
                waited: started.elapsed(),
            });
        }
        std::thread::sleep(pause);
        // Back off to 20 ms: a real scope's status query costs it time too.
        pause = (pause * 2).min(Duration::from_millis(20));
    }
}
