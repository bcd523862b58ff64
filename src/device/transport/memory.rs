//! An in-memory transport: the host side of a connection to an instrument that lives in the
//! same process (a mock scope, or a scripted fake from `test_support` in a test), with no I/O
//! at all.
//!
//! The instrument side is any `Read + Write` value: commands the host writes go straight into
//! it, and the host's reads take what it has queued. An instrument with nothing queued answers
//! a read with `io::ErrorKind::TimedOut`, which is what a silent real instrument looks like
//! after the transport's timeout, so tests of timeouts run instantly.

use super::Transport;
use std::io::{self, Read, Write};
use std::time::Duration;

/// The host side of an in-process connection to `instrument`.
pub struct MemoryTransport<D> {
    instrument: D,
    timeout: Duration,
    name: String,
}

impl<D: Read + Write + Send> MemoryTransport<D> {
    pub fn new(instrument: D, name: impl Into<String>) -> Self {
        MemoryTransport {
            instrument,
            timeout: Duration::from_secs(2),
            name: name.into(),
        }
    }

    /// The instrument behind this connection, for tests that inspect what it received.
    pub fn instrument(&self) -> &D {
        &self.instrument
    }

    pub fn instrument_mut(&mut self) -> &mut D {
        &mut self.instrument
    }

    pub fn into_instrument(self) -> D {
        self.instrument
    }
}

impl<D: Read + Write + Send> Read for MemoryTransport<D> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.instrument.read(buf)
    }
}

impl<D: Read + Write + Send> Write for MemoryTransport<D> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.instrument.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.instrument.flush()
    }
}

impl<D: Read + Write + Send> Transport for MemoryTransport<D> {
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        self.timeout = timeout;
        Ok(())
    }
    fn timeout(&self) -> Duration {
        self.timeout
    }
    fn describe(&self) -> String {
        self.name.clone()
    }
    fn lines_may_share_a_write(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::scripted::ScriptedInstrument;

    #[test]
    fn scripted_instrument_records_commands_and_times_out_when_silent() {
        let mut script = ScriptedInstrument::new();
        script.queue_reply(b"RIGOL,DS1054Z,X,1\n".to_vec());
        let mut link = MemoryTransport::new(script, "mock::test");
        link.write_all(b"*IDN?\n").unwrap();
        let mut reply = [0u8; 64];
        let n = link.read(&mut reply).unwrap();
        assert_eq!(&reply[..n], b"RIGOL,DS1054Z,X,1\n");
        assert_eq!(link.instrument().received, b"*IDN?\n");
        let err = link.read(&mut reply).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::TimedOut);
    }
}
