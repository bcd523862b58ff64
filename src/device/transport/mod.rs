//! The one trait every byte pipe to an instrument implements (serial, USBTMC, TCP, VXI-11,
//! HiSLIP, in-memory).
//!
//! A transport moves bytes and nothing else: it knows nothing of SCPI. Reads honour the timeout
//! set with [`Transport::set_timeout`] and fail with `io::ErrorKind::TimedOut` when it passes, so
//! a silent instrument never hangs the caller. Message-based transports (USBTMC, VXI-11, HiSLIP) end a read at a
//! message boundary; stream transports (TCP, serial) return what has arrived.

pub mod hislip;
pub mod memory;
pub mod open;
pub mod read_more;
pub mod serial;
pub mod tcp;
pub mod usbtmc;
pub mod vxi11;

use std::io::{self, Read, Write};
use std::time::Duration;

/// A bidirectional byte pipe to one instrument.
pub trait Transport: Read + Write + Send {
    /// Limit how long a single read or write may wait before failing with `TimedOut`.
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()>;

    /// The timeout currently in force.
    fn timeout(&self) -> Duration;

    /// Bring the device's I/O back to a known state after a fault (USBTMC INITIATE_CLEAR, a
    /// serial buffer flush); stream transports without such a control return `Ok(())`.
    fn clear(&mut self) -> io::Result<()> {
        Ok(())
    }

    /// What the user would call this connection, for messages (`TCPIP0::10.0.0.2::5025::SOCKET`).
    fn describe(&self) -> String;

    /// Whether several newline-terminated commands may go in one write. On a byte stream (a
    /// socket, a serial line) the instrument cannot tell one write from several, so batching
    /// only saves system calls and wake-ups; a message transport (USBTMC) would put them in one
    /// bulk message, which not every instrument parses, so it says no.
    fn lines_may_share_a_write(&self) -> bool {
        false
    }

    /// Append up to `n` bytes to `out`, fewer only if the stream ends first; returns how many
    /// came. Room is made as the data arrives (a megabyte at a time, or as much as already
    /// came), never all of `n` at once: a device that claims a lot and sends little costs what
    /// it sent. A transport whose own reader can fill a vector without zeroing it first
    /// (a socket) says so by overriding this.
    fn read_append(&mut self, out: &mut Vec<u8>, n: usize) -> io::Result<usize> {
        const AHEAD: usize = 1 << 20;
        let start = out.len();
        let target = start + n;
        while out.len() < target {
            let mut at = out.len();
            let room = target.min(at + AHEAD.max(at - start));
            out.resize(room, 0);
            while at < room {
                match self.read(&mut out[at..room]) {
                    Ok(0) => {
                        out.truncate(at);
                        return Ok(at - start);
                    }
                    Ok(k) => at += k,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(e) => {
                        out.truncate(at);
                        return Err(e);
                    }
                }
            }
        }
        Ok(n)
    }
}

impl<T: Transport + ?Sized> Transport for Box<T> {
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        (**self).set_timeout(timeout)
    }
    fn timeout(&self) -> Duration {
        (**self).timeout()
    }
    fn clear(&mut self) -> io::Result<()> {
        (**self).clear()
    }
    fn describe(&self) -> String {
        (**self).describe()
    }
    fn lines_may_share_a_write(&self) -> bool {
        (**self).lines_may_share_a_write()
    }
    fn read_append(&mut self, out: &mut Vec<u8>, n: usize) -> io::Result<usize> {
        (**self).read_append(out, n)
    }
}
