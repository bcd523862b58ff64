//! Raw SCPI over a TCP socket (`TCPIP0::HOST::5025::SOCKET`), with `std::net`.
//!
//! The socket carries SCPI text and blocks with no framing, so this is a stream transport: a
//! read returns whatever has arrived. Every read and write has a timeout (a silent instrument
//! fails with `TimedOut` instead of hanging), Nagle's algorithm is off (a short query must not
//! wait 40 ms for an ACK), and a peer that closes the connection is an `UnexpectedEof` error
//! naming the instrument rather than a silent zero-length read a caller might spin on.

use super::Transport;
use crate::device::resource::Host;
use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// The port instruments listen on for raw SCPI (IANA "scpi-raw").
pub const SCPI_RAW_PORT: u16 = 5025;

/// Why a TCP connection to an instrument could not be made.
#[derive(Debug, thiserror::Error)]
pub enum TcpConnectError {
    #[error("cannot resolve the host `{host}`: {source}")]
    Resolve {
        host: String,
        #[source]
        source: io::Error,
    },
    #[error("the host `{host}` resolves to no address")]
    NoAddress { host: String },
    #[error(
        "{resource}: nothing accepts connections on {address} (is the instrument on, its LAN socket / raw SCPI port enabled, and the port right? a Rigol DS1000Z listens on 5555, Siglent SDS and Keysight InfiniiVision on 5025, Tektronix MSO4/5/6 on 4000)"
    )]
    Refused {
        resource: String,
        address: SocketAddr,
    },
    #[error(
        "{resource}: no answer from {address} within {timeout_s} s (check the address, the cable, and that this machine is on the instrument's network)"
    )]
    TimedOut {
        resource: String,
        address: SocketAddr,
        timeout_s: f64,
    },
    #[error("{resource}: cannot connect to {address}: {source}")]
    Other {
        resource: String,
        address: SocketAddr,
        #[source]
        source: io::Error,
    },
    #[error("the timeout must be longer than zero")]
    ZeroTimeout,
}

/// A connected raw-SCPI socket.
#[derive(Debug)]
pub struct TcpTransport {
    stream: TcpStream,
    timeout: Duration,
    name: String,
}

impl TcpTransport {
    /// Connect to `host:port`, trying each address the host resolves to, each within `timeout`.
    pub fn connect(host: &Host, port: u16, timeout: Duration) -> Result<Self, TcpConnectError> {
        if timeout.is_zero() {
            return Err(TcpConnectError::ZeroTimeout);
        }
        let resource = format!("TCPIP0::{host}::{port}::SOCKET");
        let socket_host = host.to_socket_host();
        let addresses: Vec<SocketAddr> = (socket_host.as_str(), port)
            .to_socket_addrs()
            .map_err(|source| TcpConnectError::Resolve {
                host: socket_host.clone(),
                source,
            })?
            .collect();
        let mut last_error = TcpConnectError::NoAddress { host: socket_host };
        for address in addresses {
            match TcpStream::connect_timeout(&address, timeout) {
                Ok(stream) => {
                    return Self::from_stream(stream, resource.clone(), timeout).map_err(
                        |source| TcpConnectError::Other {
                            resource: resource.clone(),
                            address,
                            source,
                        },
                    );
                }
                Err(source) => {
                    last_error = match source.kind() {
                        io::ErrorKind::ConnectionRefused => TcpConnectError::Refused {
                            resource: resource.clone(),
                            address,
                        },
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock => {
                            TcpConnectError::TimedOut {
                                resource: resource.clone(),
                                address,
                                timeout_s: timeout.as_secs_f64(),
                            }
                        }
                        _ => TcpConnectError::Other {
                            resource: resource.clone(),
                            address,
                            source,
                        },
                    }
                }
            }
        }
        Err(last_error)
    }

    /// Wrap an already connected stream (a test's loopback pair, an accepted connection).
    pub fn from_stream(
        stream: TcpStream,
        name: impl Into<String>,
        timeout: Duration,
    ) -> io::Result<Self> {
        stream.set_nodelay(true)?;
        let mut transport = TcpTransport {
            stream,
            timeout,
            name: name.into(),
        };
        transport.set_timeout(timeout)?;
        Ok(transport)
    }

    /// Name the connection as the user wrote it (`TCPIP1::scope::5025::SOCKET`), for messages.
    pub fn renamed(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The socket underneath, for callers that need its addresses or options.
    pub fn stream(&self) -> &TcpStream {
        &self.stream
    }

    /// A socket timeout surfaces as `WouldBlock` on Unix and `TimedOut` on Windows; callers
    /// see `TimedOut` with the instrument's name either way.
    fn map_error(&self, error: io::Error, doing: &str) -> io::Error {
        match error.kind() {
            io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut => io::Error::new(
                io::ErrorKind::TimedOut,
                format!(
                    "{}: {doing} timed out after {} s",
                    self.name,
                    self.timeout.as_secs_f64()
                ),
            ),
            kind @ (io::ErrorKind::ConnectionReset
            | io::ErrorKind::ConnectionAborted
            | io::ErrorKind::BrokenPipe) => io::Error::new(
                kind,
                format!(
                    "{}: the instrument dropped the connection ({error})",
                    self.name
                ),
            ),
            _ => error,
        }
    }
}

impl Read for TcpTransport {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        match self.stream.read(buf) {
            Ok(0) => Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                format!("{}: the instrument closed the connection", self.name),
            )),
            Ok(n) => Ok(n),
            Err(error) => Err(self.map_error(error, "read")),
        }
    }
}

impl Write for TcpTransport {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.stream
            .write(buf)
            .map_err(|error| self.map_error(error, "write"))
    }
    fn flush(&mut self) -> io::Result<()> {
        self.stream
            .flush()
            .map_err(|error| self.map_error(error, "flush"))
    }
}

impl Transport for TcpTransport {
    fn lines_may_share_a_write(&self) -> bool {
        true
    }

    /// Through std's own reader of a socket, which fills the vector's spare room as data
    /// arrives without zeroing it first (a megabyte block otherwise costs a megabyte of memset).
    fn read_append(&mut self, out: &mut Vec<u8>, n: usize) -> io::Result<usize> {
        (&self.stream)
            .take(n as u64)
            .read_to_end(out)
            .map_err(|error| self.map_error(error, "read"))
    }
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        if timeout.is_zero() {
            // std refuses a zero socket timeout; say so in words.
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the timeout must be longer than zero",
            ));
        }
        self.stream.set_read_timeout(Some(timeout))?;
        self.stream.set_write_timeout(Some(timeout))?;
        self.timeout = timeout;
        Ok(())
    }

    fn timeout(&self) -> Duration {
        self.timeout
    }

    /// A raw socket has no device clear; discard what has already arrived (the late end of a
    /// reply that timed out) so the next query reads its own answer. Waits at most 10 ms for
    /// bytes in flight and gives up after 64 MiB, so a device that never stops talking cannot
    /// hold the caller.
    fn clear(&mut self) -> io::Result<()> {
        const QUIET: Duration = Duration::from_millis(10);
        const LIMIT_BYTES: usize = 64 << 20;
        self.stream.set_read_timeout(Some(QUIET))?;
        let mut scratch = [0u8; 8192];
        let mut discarded = 0usize;
        let started = Instant::now();
        let outcome = loop {
            if discarded >= LIMIT_BYTES || started.elapsed() > self.timeout {
                break Ok(());
            }
            match self.stream.read(&mut scratch) {
                Ok(0) => {
                    break Err(io::Error::new(
                        io::ErrorKind::UnexpectedEof,
                        format!("{}: the instrument closed the connection", self.name),
                    ));
                }
                Ok(n) => discarded += n,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
                {
                    break Ok(());
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => break Err(self.map_error(e, "clear")),
            }
        };
        self.stream.set_read_timeout(Some(self.timeout))?;
        outcome
    }

    fn describe(&self) -> String {
        self.name.clone()
    }
}

impl Drop for TcpTransport {
    fn drop(&mut self) {
        // Tell the instrument we are gone now rather than when the socket is reaped; some
        // instruments accept only one client at a time.
        let _ = self.stream.shutdown(Shutdown::Both);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{BufRead, BufReader};
    use std::net::{Ipv4Addr, TcpListener};
    use std::thread;

    fn loopback() -> Host {
        Host::Ip(Ipv4Addr::LOCALHOST.into())
    }

    /// A one-connection SCPI echo server: answers `*IDN?` with an identity and `ECHO x` with x.
    fn serve_one(listener: TcpListener) -> thread::JoinHandle<Vec<String>> {
        thread::spawn(move || {
            let (socket, _) = listener.accept().expect("accept");
            let mut writer = socket.try_clone().expect("clone");
            let mut seen = Vec::new();
            for line in BufReader::new(socket).lines() {
                let Ok(line) = line else { break };
                if line == "*IDN?" {
                    writer.write_all(b"TPRF,LOOPBACK,0,1\n").expect("reply");
                } else if let Some(rest) = line.strip_prefix("ECHO ") {
                    writer
                        .write_all(format!("{rest}\n").as_bytes())
                        .expect("reply");
                }
                seen.push(line);
            }
            seen
        })
    }

    fn read_line(link: &mut TcpTransport) -> io::Result<String> {
        let mut line = Vec::new();
        let mut byte = [0u8; 1];
        while !line.ends_with(b"\n") {
            link.read_exact(&mut byte)?;
            line.push(byte[0]);
        }
        Ok(String::from_utf8_lossy(&line).into_owned())
    }

    #[test]
    fn queries_a_loopback_instrument_with_nodelay() {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        let server = serve_one(listener);
        let mut link = TcpTransport::connect(&loopback(), port, Duration::from_secs(5)).unwrap();
        assert!(link.stream().nodelay().unwrap());
        assert_eq!(
            link.describe(),
            format!("TCPIP0::127.0.0.1::{port}::SOCKET")
        );
        link.write_all(b"*IDN?\n").unwrap();
        assert_eq!(read_line(&mut link).unwrap(), "TPRF,LOOPBACK,0,1\n");
        link.write_all(b"ECHO 42\n").unwrap();
        assert_eq!(read_line(&mut link).unwrap(), "42\n");
        drop(link);
        assert_eq!(server.join().unwrap(), vec!["*IDN?", "ECHO 42"]);
    }

    #[test]
    fn read_append_takes_exactly_what_was_asked_and_says_when_the_peer_stopped_short() {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        let server = std::thread::spawn(move || {
            let (mut stream, _) = listener.accept().unwrap();
            let bytes: Vec<u8> = (0..300_000u32).map(|i| (i % 251) as u8).collect();
            stream.write_all(&bytes).unwrap();
        });
        let mut link = TcpTransport::connect(&loopback(), port, Duration::from_secs(5)).unwrap();
        let mut out = b"head".to_vec();
        assert_eq!(link.read_append(&mut out, 200_000).unwrap(), 200_000);
        assert_eq!(out.len(), 200_004);
        assert!(
            out[4..]
                .iter()
                .enumerate()
                .all(|(i, &b)| b == (i % 251) as u8)
        );
        server.join().unwrap();
        // 100 000 bytes are left, then the peer has closed: 100 000 of the 150 000 asked.
        assert_eq!(link.read_append(&mut out, 150_000).unwrap(), 100_000);
        assert_eq!(out.len(), 300_004);
    }

    #[test]
    fn silent_instrument_times_out_with_its_name() {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        let server = serve_one(listener);
        let mut link = TcpTransport::connect(&loopback(), port, Duration::from_millis(50)).unwrap();
        link.write_all(b"NOTHING\n").unwrap();
        let started = Instant::now();
        let err = read_line(&mut link).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::TimedOut);
        assert!(err.to_string().contains("SOCKET: read timed out"), "{err}");
        // Generous upper bound: the point is that it returned, not how fast.
        assert!(started.elapsed() < Duration::from_secs(5));
        drop(link);
        server.join().unwrap();
    }

    #[test]
    fn closed_connection_is_an_error_not_a_zero_read() {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        let server = thread::spawn(move || {
            let (mut socket, _) = listener.accept().unwrap();
            socket.write_all(b"PART").unwrap();
        });
        let mut link = TcpTransport::connect(&loopback(), port, Duration::from_secs(5)).unwrap();
        server.join().unwrap();
        let mut buf = [0u8; 16];
        let mut got = Vec::new();
        let err = loop {
            match link.read(&mut buf) {
                Ok(n) => got.extend_from_slice(&buf[..n]),
                Err(err) => break err,
            }
        };
        assert_eq!(got, b"PART");
        assert_eq!(err.kind(), io::ErrorKind::UnexpectedEof);
        assert!(err.to_string().contains("closed the connection"), "{err}");
    }

    #[test]
    fn refused_connection_says_what_to_check() {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        drop(listener);
        let err = TcpTransport::connect(&loopback(), port, Duration::from_secs(2)).unwrap_err();
        assert!(matches!(err, TcpConnectError::Refused { .. }), "{err:?}");
        assert!(err.to_string().contains("raw SCPI port enabled"), "{err}");
    }

    #[test]
    fn zero_timeouts_are_refused_in_words() {
        let err = TcpTransport::connect(&loopback(), 1, Duration::ZERO).unwrap_err();
        assert!(matches!(err, TcpConnectError::ZeroTimeout));
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        let mut link = TcpTransport::connect(&loopback(), port, Duration::from_secs(1)).unwrap();
        let err = link.set_timeout(Duration::ZERO).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert_eq!(link.timeout(), Duration::from_secs(1));
    }

    #[test]
    fn clear_discards_a_late_reply() {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        let server = serve_one(listener);
        let mut link = TcpTransport::connect(&loopback(), port, Duration::from_secs(5)).unwrap();
        link.write_all(b"ECHO stale\n*IDN?\n").unwrap();
        // Wait until both replies are here, as after a query whose reply came too late.
        let mut pending = [0u8; 64];
        let deadline = Instant::now() + Duration::from_secs(5);
        while link.stream().peek(&mut pending).unwrap_or(0) < "stale\nTPRF,LOOPBACK,0,1\n".len()
            && Instant::now() < deadline
        {
            thread::sleep(Duration::from_millis(1));
        }
        link.clear().unwrap();
        assert_eq!(link.timeout(), Duration::from_secs(5));
        link.write_all(b"ECHO fresh\n").unwrap();
        assert_eq!(read_line(&mut link).unwrap(), "fresh\n");
        drop(link);
        server.join().unwrap();
    }

    #[test]
    fn connects_over_ipv6_loopback_when_available() {
        let Ok(listener) = TcpListener::bind("[::1]:0") else {
            eprintln!("skipped: this machine has no IPv6 loopback");
            return;
        };
        let port = listener.local_addr().unwrap().port();
        let server = serve_one(listener);
        let host = Host::Ip("::1".parse().unwrap());
        let mut link = TcpTransport::connect(&host, port, Duration::from_secs(5)).unwrap();
        assert_eq!(link.describe(), format!("TCPIP0::[::1]::{port}::SOCKET"));
        link.write_all(b"*IDN?\n").unwrap();
        assert_eq!(read_line(&mut link).unwrap(), "TPRF,LOOPBACK,0,1\n");
        drop(link);
        server.join().unwrap();
    }
}
