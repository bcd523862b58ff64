//! A scripted instrument: it records every byte the host writes and answers reads from a queue
//! of replies, for tests of drivers and transports that need an instrument but no simulation.

use std::collections::VecDeque;
use std::io::{self, Read, Write};

/// A scripted instrument for tests: it records every byte written to it and answers reads
/// from a queue of replies, one reply per read call sequence, timing out when the queue is empty.
#[derive(Debug, Default)]
pub struct ScriptedInstrument {
    pub received: Vec<u8>,
    replies: VecDeque<Vec<u8>>,
    current: Vec<u8>,
    position: usize,
}

impl ScriptedInstrument {
    pub fn new() -> Self {
        Self::default()
    }

    /// Queue bytes the instrument will send after the ones already queued.
    pub fn queue_reply(&mut self, bytes: impl Into<Vec<u8>>) {
        self.replies.push_back(bytes.into());
    }
}

impl Read for ScriptedInstrument {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.position == self.current.len() {
            match self.replies.pop_front() {
                Some(next) => {
                    self.current = next;
                    self.position = 0;
                }
                None => return Err(io::Error::new(io::ErrorKind::TimedOut, "no reply queued")),
            }
        }
        let n = buf.len().min(self.current.len() - self.position);
        buf[..n].copy_from_slice(&self.current[self.position..self.position + n]);
        self.position += n;
        Ok(n)
    }
}

impl Write for ScriptedInstrument {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.received.extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}
