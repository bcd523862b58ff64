//! One UDP question, every answer until a deadline: a datagram sent to an address (a host, a
//! broadcast address, or a multicast group) from a fresh ephemeral port, and the datagrams that
//! come back to that port, each with the address it came from. The wait is bounded whatever
//! the network does: at most `wait`, at most [`MAX_ANSWERS`] datagrams kept.

use std::io;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// Datagrams kept per question; more are read and dropped until the deadline.
pub const MAX_ANSWERS: usize = 256;
/// The largest datagram read whole: mDNS allows up to 9000 bytes (RFC 6762 section 17).
const MAX_DATAGRAM: usize = 9000;

/// A receive error on a UDP socket that says nothing about this side: no datagram yet (the
/// timeout, a signal), or an ICMP "port unreachable" for an earlier datagram, which Linux
/// reports as a refused receive (and Windows as a reset): nobody answered there, an answer of
/// none to a question, and no fault of a server that answered.
pub fn is_quiet_receive_error(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::WouldBlock
            | io::ErrorKind::TimedOut
            | io::ErrorKind::Interrupted
            | io::ErrorKind::ConnectionRefused
            | io::ErrorKind::ConnectionReset
    )
}

/// Send `question` to `target` and gather the answers that arrive within `wait`.
pub fn ask(
    target: SocketAddr,
    question: &[u8],
    wait: Duration,
) -> io::Result<Vec<(Vec<u8>, SocketAddr)>> {
    let local: SocketAddr = match target.ip() {
        IpAddr::V4(_) => (Ipv4Addr::UNSPECIFIED, 0).into(),
        IpAddr::V6(_) => (Ipv6Addr::UNSPECIFIED, 0).into(),
    };
    let socket = UdpSocket::bind(local)?;
    if let IpAddr::V4(ip) = target.ip() {
        // A directed broadcast (192.168.1.255) looks like any address from here: allowed
        // always, it changes nothing for a unicast one.
        socket.set_broadcast(true)?;
        if ip.is_multicast() {
            // RFC 6762 section 11: multicast DNS is sent with IP TTL 255.
            socket.set_multicast_ttl_v4(255)?;
        }
    }
    socket.send_to(question, target)?;
    let deadline = Instant::now() + wait;
    let mut answers = Vec::new();
    let mut buffer = vec![0u8; MAX_DATAGRAM];
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Ok(answers);
        }
        // A zero read timeout means "block for ever" to the socket: never pass one.
        socket.set_read_timeout(Some(left.max(Duration::from_millis(1))))?;
        match socket.recv_from(&mut buffer) {
            Ok((n, from)) => {
                if answers.len() < MAX_ANSWERS {
                    answers.push((buffer[..n].to_vec(), from));
                }
            }
            Err(e) if is_quiet_receive_error(&e) => {}
            Err(e) => return Err(e),
        }
    }
}
