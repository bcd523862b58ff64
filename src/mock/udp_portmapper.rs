//! The mock's portmapper on UDP, beside its TCP one at the same port (as a real instrument's
//! portmapper answers on port 111 over both): each datagram is one ONC RPC call and gets one
//! datagram back, the same GETPORT table the TCP portmapper serves
//! ([`super::vxi11_server::portmapper_reply`]). This is what a VXI-11 broadcast scan
//! (`tprf devices --lan`, or other VISA libraries' resource listing) asks. Stateless: nothing
//! a client sends is kept, and a datagram that is not a call is dropped unanswered.

use super::datagram_server::serve_datagrams;
use super::vxi11_server::{Vxi11Ports, portmapper_reply};
use std::io;
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// The largest call read whole; a GETPORT call is 56 bytes.
const MAX_CALL_BYTES: usize = 1024;

/// Answer calls on `socket` until `stop` is set.
pub fn serve_portmapper_udp(
    socket: UdpSocket,
    ports: Vxi11Ports,
    stop: Arc<AtomicBool>,
) -> io::Result<()> {
    serve_datagrams(socket, MAX_CALL_BYTES, stop, |call| {
        portmapper_reply(call, ports)
    })
}
