//! The mock's portmapper on UDP, beside its TCP one at the same port (as a real instrument's
//! portmapper answers on port 111 over both): each datagram is one ONC RPC call and gets one
//! datagram back, the same GETPORT table the TCP portmapper serves
//! ([`super::vxi11_server::portmapper_reply`]). This is what a VXI-11 broadcast scan
//! (`tprf devices --lan`, or other VISA libraries' resource listing) asks. Stateless: nothing
//! a client sends is kept, and a datagram that is not a call is dropped unanswered.

use super::server::TICK;
use super::vxi11_server::{Vxi11Ports, portmapper_reply};
use std::io;
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The largest call read whole; a GETPORT call is 56 bytes.
const MAX_CALL_BYTES: usize = 1024;

/// Answer calls on `socket` until `stop` is set.
pub fn serve_portmapper_udp(
    socket: UdpSocket,
    ports: Vxi11Ports,
    stop: Arc<AtomicBool>,
) -> io::Result<()> {
    socket.set_read_timeout(Some(TICK))?;
    let mut buffer = [0u8; MAX_CALL_BYTES];
    while !stop.load(Ordering::Relaxed) {
        let (n, from) = match socket.recv_from(&mut buffer) {
            Ok(got) => got,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                        | io::ErrorKind::ConnectionRefused
                        | io::ErrorKind::ConnectionReset
                ) =>
            {
                continue;
            }
            Err(e) => return Err(e),
        };
        if let Some(reply) = portmapper_reply(&buffer[..n], ports) {
            // A client gone before the answer is not the server's failure.
            let _ = socket.send_to(&reply, from);
        }
    }
    Ok(())
}
