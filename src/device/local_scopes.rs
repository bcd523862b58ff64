//! Raw SCPI sockets answering on this machine: `tprf devices` asks `*IDN?` on loopback at the
//! ports the supported scopes ship with (and any the user adds), so a running `tprf mock-scope`,
//! or a scope's socket forwarded to this machine, is listed with the resource string that opens
//! it. Only loopback is asked: nothing leaves the machine.

use crate::device::scope::Dialect;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpStream};
use std::time::Duration;

/// How long one port may take to accept and answer: a closed loopback port refuses at once, a
/// listener that is not SCPI stays silent and is given up on.
const CONNECT_TIMEOUT: Duration = Duration::from_millis(200);
const REPLY_TIMEOUT: Duration = Duration::from_millis(500);
/// The longest identity line read (an `*IDN?` reply is under 100 bytes).
const MAX_REPLY: u64 = 512;

/// A raw SCPI socket that answered, and its `*IDN?` reply.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LocalScope {
    pub port: u16,
    pub identity: String,
}

impl LocalScope {
    pub fn resource(&self) -> String {
        format!("TCPIP0::127.0.0.1::{}::SOCKET", self.port)
    }
}

/// The ports asked by default: every supported dialect's raw socket port, each once.
pub fn default_ports() -> Vec<u16> {
    let mut ports: Vec<u16> = Dialect::ALL.iter().map(|d| d.raw_socket_port()).collect();
    ports.sort_unstable();
    ports.dedup();
    ports
}

/// Ask `*IDN?` on loopback at each of `ports`; those that answer with a line, in port order.
pub fn probe(ports: &[u16]) -> Vec<LocalScope> {
    let mut found: Vec<LocalScope> = ports
        .iter()
        .filter_map(|&port| ask(port).map(|identity| LocalScope { port, identity }))
        .collect();
    found.sort_by_key(|s| s.port);
    found.dedup_by_key(|s| s.port);
    found
}

fn ask(port: u16) -> Option<String> {
    let address = SocketAddr::from((Ipv4Addr::LOCALHOST, port));
    let mut stream = TcpStream::connect_timeout(&address, CONNECT_TIMEOUT).ok()?;
    stream.set_read_timeout(Some(REPLY_TIMEOUT)).ok()?;
    stream.set_write_timeout(Some(REPLY_TIMEOUT)).ok()?;
    stream.write_all(b"*IDN?\n").ok()?;
    let mut line = String::new();
    BufReader::new(stream.take(MAX_REPLY))
        .read_line(&mut line)
        .ok()?;
    let identity = line.trim();
    // An identity has its four comma-separated fields; anything else is not a SCPI instrument.
    (identity.split(',').count() >= 4 && identity.chars().all(|c| !c.is_control()))
        .then(|| identity.to_string())
}
