//! The receive loop the mock's UDP services share (the portmapper on UDP, the DNS-SD
//! responder): each datagram is one question answered by at most one datagram to where it came
//! from, the stop flag seen within a tick, and the receive errors a UDP socket reports for
//! someone else's trouble skipped.

use super::server::TICK;
use crate::device::lan::udp_exchange::is_quiet_receive_error;
use std::io;
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Answer datagrams of at most `max_bytes` on `socket` with `answer` until `stop` is set;
/// `None` leaves a datagram unanswered.
pub fn serve_datagrams(
    socket: UdpSocket,
    max_bytes: usize,
    stop: Arc<AtomicBool>,
    mut answer: impl FnMut(&[u8]) -> Option<Vec<u8>>,
) -> io::Result<()> {
    socket.set_read_timeout(Some(TICK))?;
    let mut buffer = vec![0u8; max_bytes];
    while !stop.load(Ordering::Relaxed) {
        let (n, from) = match socket.recv_from(&mut buffer) {
            Ok(got) => got,
            Err(e) if is_quiet_receive_error(&e) => continue,
            Err(e) => return Err(e),
        };
        if let Some(reply) = answer(&buffer[..n]) {
            // A client gone before the answer is not the server's failure.
            let _ = socket.send_to(&reply, from);
        }
    }
    Ok(())
}
