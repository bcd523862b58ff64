//! A SCPI session over one transport: send a command line, read a reply line, read a block.
//!
//! The port keeps the bytes it has read but not yet handed out, so a reply that arrives in pieces
//! (a TCP segment, a USBTMC message, a serial burst) or glued to the next one is handled alike.

use super::block::{BlockError, parse_block_header};
use super::{ScpiError, preview};
use crate::device::transport::Transport;
use std::io::{self, ErrorKind};

/// Longest reply line accepted by default: preambles and identities are a few hundred bytes.
pub const DEFAULT_MAX_LINE_BYTES: usize = 64 * 1024;

/// How much is asked of the transport per read; a block payload is read in pieces of this size.
const READ_CHUNK_BYTES: usize = 256 * 1024;

pub struct ScpiPort<T> {
    transport: T,
    /// Bytes read from the transport are `buffer[..filled]`; the rest is initialised room kept
    /// between reads, so a read does not zero a fresh 64 KiB first.
    buffer: Vec<u8>,
    filled: usize,
    /// Bytes of `buffer` already handed out.
    consumed: usize,
    max_line_bytes: usize,
    /// A block was just read: its terminating newline may still be on its way, and belongs to it.
    after_block: bool,
}

impl<T: Transport> ScpiPort<T> {
    pub fn new(transport: T) -> Self {
        ScpiPort {
            transport,
            buffer: Vec::new(),
            filled: 0,
            consumed: 0,
            max_line_bytes: DEFAULT_MAX_LINE_BYTES,
            after_block: false,
        }
    }

    pub fn with_max_line_bytes(mut self, limit: usize) -> Self {
        self.max_line_bytes = limit.max(1);
        self
    }

    pub fn transport(&self) -> &T {
        &self.transport
    }

    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    pub fn into_transport(self) -> T {
        self.transport
    }

    pub fn describe(&self) -> String {
        self.transport.describe()
    }

    /// Write one command, newline-terminated.
    pub fn send(&mut self, command: &str) -> Result<(), ScpiError> {
        let mut line = Vec::with_capacity(command.len() + 1);
        line.extend_from_slice(command.as_bytes());
        line.push(b'\n');
        let result = self
            .transport
            .write_all(&line)
            .and_then(|()| self.transport.flush());
        result.map_err(|source| self.io_error(source, &format!("sending {command:?}")))
    }

    /// Write several commands, each newline-terminated: in one write where the transport
    /// allows it (one segment, one wake-up of the instrument), else one write each.
    pub fn send_lines<S: AsRef<str>>(&mut self, commands: &[S]) -> Result<(), ScpiError> {
        if commands.len() < 2 || !self.transport.lines_may_share_a_write() {
            return commands.iter().try_for_each(|c| self.send(c.as_ref()));
        }
        let mut batch = Vec::with_capacity(commands.iter().map(|c| c.as_ref().len() + 1).sum());
        for command in commands {
            batch.extend_from_slice(command.as_ref().as_bytes());
            batch.push(b'\n');
        }
        let result = self
            .transport
            .write_all(&batch)
            .and_then(|()| self.transport.flush());
        result.map_err(|source| {
            let first = commands[0].as_ref();
            let n = commands.len();
            self.io_error(source, &format!("sending {first:?} and {} more", n - 1))
        })
    }

    /// Send a query and read its one-line reply, without the line terminator.
    pub fn query(&mut self, command: &str) -> Result<String, ScpiError> {
        self.send(command)?;
        self.read_line(command)
    }

    /// Send `commands` (no replies), then `query`, together where the transport allows, and
    /// read the query's one-line reply: one round trip for a setup and the question after it.
    pub fn query_after<S: AsRef<str>>(
        &mut self,
        commands: &[S],
        query: &str,
    ) -> Result<String, ScpiError> {
        let mut lines: Vec<&str> = commands.iter().map(|c| c.as_ref()).collect();
        lines.push(query);
        self.send_lines(&lines)?;
        self.read_line(query)
    }

    /// Read one reply line (up to `\n`), without `\r\n`; `waiting_for` names it in errors.
    pub fn read_line(&mut self, waiting_for: &str) -> Result<String, ScpiError> {
        self.skip_block_terminator(waiting_for)?;
        let mut searched = 0;
        loop {
            let pending = &self.buffer[self.consumed..self.filled];
            if let Some(at) = pending[searched..].iter().position(|&b| b == b'\n') {
                let end = searched + at;
                let mut line = &pending[..end];
                if line.last() == Some(&b'\r') {
                    line = &line[..line.len() - 1];
                }
                let text = match std::str::from_utf8(line) {
                    Ok(text) => text.to_string(),
                    Err(_) => {
                        let err = ScpiError::NotText {
                            device: self.describe(),
                            waiting_for: waiting_for.to_string(),
                            preview: preview(line),
                        };
                        self.consumed += end + 1;
                        return Err(err);
                    }
                };
                self.consumed += end + 1;
                return Ok(text);
            }
            searched = pending.len();
            if searched > self.max_line_bytes {
                // Drop what we have: the rest of this line is garbage to whoever reads next.
                self.filled = 0;
                self.consumed = 0;
                return Err(ScpiError::LineTooLong {
                    device: self.describe(),
                    waiting_for: waiting_for.to_string(),
                    limit: self.max_line_bytes,
                });
            }
            self.fill(waiting_for)?;
        }
    }

    /// Read text up to and including `marker` (for replies such as Siglent's `C1:WF DAT2,#9...`
    /// whose block follows a text prefix); at most `limit` bytes are looked through.
    pub fn read_until(
        &mut self,
        marker: u8,
        limit: usize,
        waiting_for: &str,
    ) -> Result<Vec<u8>, ScpiError> {
        self.skip_block_terminator(waiting_for)?;
        let mut searched = 0;
        loop {
            let pending = &self.buffer[self.consumed..self.filled];
            if let Some(at) = pending[searched..].iter().position(|&b| b == marker) {
                let end = searched + at;
                let prefix = pending[..end].to_vec();
                self.consumed += end;
                return Ok(prefix);
            }
            searched = pending.len();
            if searched > limit {
                return Err(ScpiError::BadReply {
                    device: self.describe(),
                    command: waiting_for.to_string(),
                    reply: preview(pending),
                    expected: format!("a '{}' within {limit} bytes", marker.escape_ascii()),
                });
            }
            self.fill(waiting_for)?;
        }
    }

    /// Read a definite-length block, appending its payload to `out`; refuses a claimed length
    /// above `cap` before allocating. Returns the payload length.
    pub fn read_block_into(
        &mut self,
        out: &mut Vec<u8>,
        cap: usize,
        waiting_for: &str,
    ) -> Result<usize, ScpiError> {
        self.skip_block_terminator(waiting_for)?;
        let header = loop {
            match parse_block_header(&self.buffer[self.consumed..self.filled], cap) {
                Ok(Some(header)) => break header,
                Ok(None) => self.fill(waiting_for)?,
                Err(source) => {
                    self.discard_buffered();
                    return Err(ScpiError::Block {
                        device: self.describe(),
                        waiting_for: waiting_for.to_string(),
                        source,
                    });
                }
            }
        };
        self.consumed += header.header_len;
        let wanted = header.payload_len;
        let start = out.len();
        let target = start + wanted;
        let buffered = (self.filled - self.consumed).min(wanted);
        out.extend_from_slice(&self.buffer[self.consumed..self.consumed + buffered]);
        self.consumed += buffered;
        // The rest straight into `out`, as it arrives; room is made with the data, not with
        // the claim (see `Transport::read_append`). A cut block leaves `out` as it was: half a
        // record is no record.
        let missing = target - out.len();
        if missing > 0 {
            let result = self.transport.read_append(out, missing);
            let got = out.len() - start;
            match result {
                Ok(n) if n == missing => {}
                Ok(_) => {
                    out.truncate(start);
                    return Err(self.truncated(got, wanted, waiting_for, None));
                }
                Err(e) => {
                    out.truncate(start);
                    return Err(self.truncated(got, wanted, waiting_for, Some(e)));
                }
            }
        }
        self.after_block = true;
        Ok(wanted)
    }

    /// Forget every byte read but not yet used (after an error, before retrying).
    pub fn discard_buffered(&mut self) {
        self.filled = 0;
        self.consumed = 0;
        self.after_block = false;
    }

    fn truncated(
        &mut self,
        got: usize,
        wanted: usize,
        waiting_for: &str,
        cause: Option<io::Error>,
    ) -> ScpiError {
        self.discard_buffered();
        match cause {
            Some(e) if e.kind() == ErrorKind::TimedOut => ScpiError::Timeout {
                device: self.describe(),
                waiting_for: format!("{waiting_for} (block cut after {got} of {wanted} bytes)"),
                timeout: self.transport.timeout(),
            },
            Some(e) => self.io_error(e, &format!("reading the block for {waiting_for}")),
            None => ScpiError::Block {
                device: self.describe(),
                waiting_for: waiting_for.to_string(),
                source: BlockError::Truncated {
                    claimed: wanted,
                    available: got,
                },
            },
        }
    }

    /// Drop the `\n` (or `\r\n`, or Siglent's `\n\n`) that ends a block just read, if it is there;
    /// waiting for it is not worth a timeout, so only bytes already arrived, or arriving with
    /// the next reply, are looked at.
    fn skip_block_terminator(&mut self, waiting_for: &str) -> Result<(), ScpiError> {
        if !self.after_block {
            return Ok(());
        }
        if self.consumed == self.filled {
            self.fill(waiting_for)?;
        }
        let mut dropped = 0;
        while dropped < 3 {
            match self.buffer[..self.filled].get(self.consumed) {
                Some(b'\n' | b'\r') => {
                    self.consumed += 1;
                    dropped += 1;
                }
                _ => break,
            }
            if self.consumed == self.filled && dropped < 2 {
                break;
            }
        }
        self.after_block = false;
        Ok(())
    }

    /// Read whatever the transport has into the buffer.
    fn fill(&mut self, waiting_for: &str) -> Result<(), ScpiError> {
        if self.consumed == self.filled {
            self.filled = 0;
            self.consumed = 0;
        } else if self.consumed > READ_CHUNK_BYTES {
            self.buffer.copy_within(self.consumed..self.filled, 0);
            self.filled -= self.consumed;
            self.consumed = 0;
        }
        // Room for one read of up to 64 KiB; zeroed once, when the buffer grows.
        let want = self.filled + READ_CHUNK_BYTES.min(64 * 1024);
        if self.buffer.len() < want {
            self.buffer.resize(want, 0);
        }
        let before = self.filled;
        loop {
            match self.transport.read(&mut self.buffer[before..want]) {
                Ok(0) => {
                    return Err(ScpiError::Closed {
                        device: self.describe(),
                        waiting_for: waiting_for.to_string(),
                    });
                }
                Ok(n) => {
                    self.filled = before + n;
                    return Ok(());
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => {
                    if e.kind() == ErrorKind::TimedOut || e.kind() == ErrorKind::WouldBlock {
                        return Err(ScpiError::Timeout {
                            device: self.describe(),
                            waiting_for: waiting_for.to_string(),
                            timeout: self.transport.timeout(),
                        });
                    }
                    return Err(self.io_error(e, &format!("waiting for {waiting_for}")));
                }
            }
        }
    }

    fn io_error(&self, source: io::Error, action: &str) -> ScpiError {
        if source.kind() == ErrorKind::TimedOut {
            return ScpiError::Timeout {
                device: self.describe(),
                waiting_for: action.to_string(),
                timeout: self.transport.timeout(),
            };
        }
        ScpiError::Io {
            device: self.describe(),
            action: action.to_string(),
            source,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::transport::memory::MemoryTransport;
    use crate::test_support::scripted::ScriptedInstrument;

    fn port_with(replies: &[&[u8]]) -> ScpiPort<MemoryTransport<ScriptedInstrument>> {
        let mut script = ScriptedInstrument::new();
        for r in replies {
            script.queue_reply(r.to_vec());
        }
        ScpiPort::new(MemoryTransport::new(script, "mock::test"))
    }

    #[test]
    fn reads_lines_split_and_glued_across_reads() {
        let mut port = port_with(&[b"RIGOL,DS", b"1054Z,S,F\r\n0.5\n"]);
        assert_eq!(port.query("*IDN?").unwrap(), "RIGOL,DS1054Z,S,F");
        assert_eq!(port.read_line("next").unwrap(), "0.5");
        assert_eq!(port.transport().instrument().received, b"*IDN?\n");
        assert!(matches!(
            port.read_line("silence"),
            Err(ScpiError::Timeout { .. })
        ));
    }

    #[test]
    fn a_line_without_end_is_refused_at_the_limit() {
        let long = vec![b'x'; 5000];
        let mut port = port_with(&[&long, &long]).with_max_line_bytes(4096);
        assert!(matches!(
            port.read_line("preamble"),
            Err(ScpiError::LineTooLong { limit: 4096, .. })
        ));
    }

    #[test]
    fn reads_a_block_in_pieces_then_the_next_line() {
        let mut port = port_with(&[b"#15he", b"llo", b"\n1\n"]);
        let mut out = Vec::new();
        assert_eq!(port.read_block_into(&mut out, 5, "data").unwrap(), 5);
        assert_eq!(out, b"hello");
        assert_eq!(port.read_line("after").unwrap(), "1");
    }

    #[test]
    fn a_cut_block_keeps_nothing_half_read_and_says_how_much_came() {
        let mut port = port_with(&[b"#210abc"]);
        let mut out = b"kept".to_vec();
        let err = port.read_block_into(&mut out, 10, "data").unwrap_err();
        assert!(err.to_string().contains("3 of 10"), "{err}");
        assert_eq!(out, b"kept");
        let err = port_with(&[b"#9999999999"])
            .read_block_into(&mut Vec::new(), 1000, "data")
            .unwrap_err();
        assert!(err.to_string().contains("more than the 1000"), "{err}");
    }

    #[test]
    fn a_huge_claim_with_little_data_costs_what_came_not_what_was_claimed() {
        let mut port = port_with(&[b"#9100000000abc"]);
        let mut out = Vec::new();
        let err = port
            .read_block_into(&mut out, 100_000_000, "data")
            .unwrap_err();
        assert!(err.to_string().contains("3 of 100000000"), "{err}");
        // Room is made a few MiB ahead of the data at most, never the claimed 100 MB.
        assert!(
            out.capacity() <= 4 * READ_CHUNK_BYTES + 64 * 1024,
            "{}",
            out.capacity()
        );
        assert!(out.is_empty());
    }

    #[test]
    fn binary_garbage_in_a_line_is_a_clear_error() {
        let mut port = port_with(&[b"\xff\xfe\n"]);
        assert!(matches!(
            port.read_line("*IDN?"),
            Err(ScpiError::NotText { .. })
        ));
    }
}
