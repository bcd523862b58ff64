//! The mock scope's output queue: reply text, and waveform blocks that point into the shot's
//! prepared codes instead of copying them, so a megabyte record goes out in one vectored write.
//!
//! A reply is queued as segments: owned bytes for text, block headers and terminators, and a
//! shared slice of the record's codes (an `Arc` the state keeps for the shot). Reading copies
//! (the in-memory transports need bytes in the caller's buffer); [`Output::write_to`] hands
//! every queued segment to one `write_vectored` call, which on a socket is one `writev`.

use std::collections::VecDeque;
use std::io::{self, IoSlice, Write};
use std::ops::Range;
use std::sync::Arc;

/// Errors kept for `SYSTem:ERRor?`, oldest first. SCPI-99 (volume 2, the error queue) says a
/// full queue keeps its oldest errors and replaces the newest with -350 "Queue overflow", so a
/// client reading the queue learns both what went wrong first and that it lost some.
pub(crate) const ERROR_QUEUE: usize = 16;

/// The overflow entry SCPI-99 defines.
pub(crate) const QUEUE_OVERFLOW: &str = "-350,\"Queue overflow\"";

/// A stretch of one shot's codes: what a data query answers, without a copy.
#[derive(Debug, Clone)]
pub(crate) struct SharedCodes {
    pub data: Arc<[u8]>,
    pub range: Range<usize>,
}

impl SharedCodes {
    pub fn as_slice(&self) -> &[u8] {
        &self.data[self.range.clone()]
    }

    pub fn len(&self) -> usize {
        self.range.len()
    }
}

enum Segment {
    Owned(Vec<u8>),
    Shared(SharedCodes),
}

impl Segment {
    fn bytes(&self) -> &[u8] {
        match self {
            Segment::Owned(v) => v,
            Segment::Shared(s) => s.as_slice(),
        }
    }
}

/// Replies queued for the client, and the error queue.
pub(crate) struct Output {
    segments: VecDeque<Segment>,
    /// Bytes of the front segment already sent.
    front_sent: usize,
    pending: usize,
    max_pending: usize,
    pub(crate) errors: VecDeque<String>,
    /// The IEEE 488.2 standard event status register (`*ESR?` reads and clears it): the error
    /// classes set bits 2 (query, -4xx), 3 (device-specific, -3xx), 4 (execution, -2xx) and
    /// 5 (command, -1xx).
    pub(crate) event_status: u8,
}

impl Output {
    pub fn new(max_pending: usize) -> Output {
        Output {
            segments: VecDeque::new(),
            front_sent: 0,
            pending: 0,
            max_pending,
            errors: VecDeque::new(),
            event_status: 0,
        }
    }

    pub fn pending(&self) -> usize {
        self.pending
    }

    /// Queue an error (`code,"text"`), as SCPI-99 says: first in, first out; when the queue is
    /// full the newest entry becomes -350 and later errors are lost until the client reads.
    pub fn push_error(&mut self, message: String) {
        self.event_status |= event_bit(&message);
        if self.errors.len() < ERROR_QUEUE {
            self.errors.push_back(message);
        } else if let Some(last) = self.errors.back_mut() {
            *last = QUEUE_OVERFLOW.to_string();
        }
    }

    /// `SYSTem:ERRor?`: the oldest error, or `0,"No error"`.
    pub fn next_error(&mut self) -> String {
        self.errors
            .pop_front()
            .unwrap_or_else(|| "0,\"No error\"".to_string())
    }

    /// Queue a reply line.
    pub fn reply(&mut self, text: &str) {
        if self.room_for(text.len() + 1) {
            self.push_owned(text.as_bytes());
            self.push_owned(b"\n");
        }
    }

    /// Queue `prefix`, a definite-length block of `payload`, and `terminator`.
    pub fn reply_block(&mut self, prefix: &str, payload: SharedCodes, terminator: &[u8]) {
        let count = payload.len().to_string();
        let header = format!("{prefix}#{}{count}", count.len());
        if self.room_for(header.len() + payload.len() + terminator.len()) {
            self.push_owned(header.as_bytes());
            if payload.len() > 0 {
                self.pending += payload.len();
                self.segments.push_back(Segment::Shared(payload));
            }
            self.push_owned(terminator);
        }
    }

    /// A block with the DS1000Z's header, always nine digits (`#9000001200`).
    pub fn reply_block_padded(&mut self, payload: SharedCodes, terminator: &[u8]) {
        let header = format!("#9{:09}", payload.len());
        if self.room_for(header.len() + payload.len() + terminator.len()) {
            self.push_owned(header.as_bytes());
            if payload.len() > 0 {
                self.pending += payload.len();
                self.segments.push_back(Segment::Shared(payload));
            }
            self.push_owned(terminator);
        }
    }

    /// Text goes onto the last owned segment when there is one, so short replies stay one segment.
    fn push_owned(&mut self, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        self.pending += bytes.len();
        // The front segment may be partly sent; appending to it is still right (sent bytes are
        // counted from its start).
        if let Some(Segment::Owned(last)) = self.segments.back_mut() {
            last.extend_from_slice(bytes);
        } else {
            self.segments.push_back(Segment::Owned(bytes.to_vec()));
        }
    }

    fn room_for(&mut self, bytes: usize) -> bool {
        if self.pending + bytes > self.max_pending {
            // IEEE 488.2's deadlock: the output queue is full and the client keeps asking.
            self.push_error("-430,\"Query DEADLOCKED; read the replies already asked for\"".into());
            false
        } else {
            true
        }
    }

    /// Mark `n` queued bytes as sent, dropping segments that are done.
    fn consume(&mut self, mut n: usize) {
        self.pending -= n;
        while n > 0 {
            let Some(front) = self.segments.front() else {
                return;
            };
            let left = front.bytes().len() - self.front_sent;
            if n < left {
                self.front_sent += n;
                return;
            }
            n -= left;
            self.segments.pop_front();
            self.front_sent = 0;
        }
        if let Some(front) = self.segments.front()
            && front.bytes().len() == self.front_sent
        {
            self.segments.pop_front();
            self.front_sent = 0;
        }
    }

    /// Copy queued bytes into `buf`; 0 when nothing is queued.
    pub fn read_into(&mut self, buf: &mut [u8]) -> usize {
        let mut copied = 0;
        while copied < buf.len() {
            let Some(front) = self.segments.front() else {
                break;
            };
            let bytes = &front.bytes()[self.front_sent..];
            let n = bytes.len().min(buf.len() - copied);
            buf[copied..copied + n].copy_from_slice(&bytes[..n]);
            copied += n;
            self.consume(n);
        }
        copied
    }

    /// Send everything queued to `sink`, every segment offered to each `write_vectored` call.
    pub fn write_to(&mut self, sink: &mut impl Write) -> io::Result<()> {
        while self.pending > 0 {
            let slices: Vec<IoSlice<'_>> = self
                .segments
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    let skip = if i == 0 { self.front_sent } else { 0 };
                    IoSlice::new(&s.bytes()[skip..])
                })
                .collect();
            let n = match sink.write_vectored(&slices) {
                Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
                Ok(n) => n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            self.consume(n);
        }
        Ok(())
    }
}

/// The event status bit an error's class sets (IEEE 488.2, section 11.5.1).
fn event_bit(message: &str) -> u8 {
    let code: i32 = message
        .split(',')
        .next()
        .and_then(|c| c.trim().parse().ok())
        .unwrap_or(0);
    match code {
        -199..=-100 => 0x20,
        -299..=-200 => 0x10,
        -399..=-300 => 0x08,
        -499..=-400 => 0x04,
        _ => 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn codes(bytes: &[u8], range: Range<usize>) -> SharedCodes {
        SharedCodes {
            data: Arc::from(bytes),
            range,
        }
    }

    /// A sink that takes at most 5 bytes per call, to exercise partial vectored writes.
    struct Trickle(Vec<u8>);
    impl Write for Trickle {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            let n = buf.len().min(5);
            self.0.extend_from_slice(&buf[..n]);
            Ok(n)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn reads_and_vectored_writes_give_the_same_bytes_in_order() {
        let fill = |out: &mut Output| {
            out.reply("1");
            out.reply_block("C1:WF DAT2,", codes(b"0123456789", 2..7), b"\n\n");
            out.reply("+8");
        };
        let expected = b"1\nC1:WF DAT2,#1523456\n\n+8\n";
        let mut read = Output::new(1000);
        fill(&mut read);
        assert_eq!(read.pending(), expected.len());
        let mut got = Vec::new();
        let mut buf = [0u8; 3];
        loop {
            let n = read.read_into(&mut buf);
            if n == 0 {
                break;
            }
            got.extend_from_slice(&buf[..n]);
        }
        assert_eq!(got, expected);
        assert_eq!(read.pending(), 0);
        let mut written = Output::new(1000);
        fill(&mut written);
        // Read a little first: the rest must still come out whole through the writer.
        let mut head = [0u8; 4];
        assert_eq!(written.read_into(&mut head), 4);
        let mut sink = Trickle(head.to_vec());
        written.write_to(&mut sink).unwrap();
        assert_eq!(sink.0, expected);
        assert_eq!(written.pending(), 0);
    }

    #[test]
    fn a_reply_beyond_the_bound_is_dropped_with_an_error() {
        let mut out = Output::new(8);
        out.reply_block("", codes(&[0; 100], 0..100), b"\n");
        assert_eq!(out.pending(), 0);
        assert_eq!(out.errors.len(), 1);
        out.reply("ok");
        assert_eq!(out.pending(), 3);
        assert!(out.next_error().starts_with("-430,"));
    }

    #[test]
    fn the_error_queue_is_first_in_first_out_and_overflows_as_scpi_99_says() {
        let mut out = Output::new(100);
        assert_eq!(out.next_error(), "0,\"No error\"");
        for i in 0..ERROR_QUEUE + 5 {
            out.push_error(format!("-222,\"Data out of range; {i}\""));
        }
        // The oldest come first; the newest slot says the queue overflowed; the rest is lost.
        for i in 0..ERROR_QUEUE - 1 {
            assert_eq!(out.next_error(), format!("-222,\"Data out of range; {i}\""));
        }
        assert_eq!(out.next_error(), QUEUE_OVERFLOW);
        assert_eq!(out.next_error(), "0,\"No error\"");
        // Execution errors set bit 4 of the event status register, command errors bit 5.
        out.push_error("-113,\"Undefined header\"".into());
        assert_eq!(out.event_status, 0x30);
    }
}
