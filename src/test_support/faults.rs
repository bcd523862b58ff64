//! The one fault catalogue: wrappers that make a working link misbehave in scripted,
//! deterministic ways, so tests can show every fault ends in a clear error and never a panic or
//! a hang.
//!
//! A [`Fault`] is positioned one of two ways. By byte: positions count every byte the wrapped
//! side has produced since the link was made; the connection drops at a byte or at a write,
//! bytes are cut out of a reply (a truncated block), overwritten with seeded garbage, delivered
//! twice (a repeated frame), the device stalls (every read times out), or answers slowly. By
//! command, on the instrument side of an in-process link (a mock scope, which has its whole
//! answer queued as soon as a command line arrives): the instrument hangs up at the n-th
//! command, stops answering from it on, or has its reply to it garbled, repeated, cut in half
//! or its block header misstating the length. [`FaultyTransport`] applies either kind, around
//! the host's side of any [`Transport`] or around an instrument's `Read + Write`
//! ([`FaultyInstrument`], which puts the faults behind USBTMC framing or a socket).
//! [`FaultyBulk`] wraps a USBTMC [`UsbBulk`] backend and corrupts reply headers: a wrong bTag,
//! a broken ~bTag, a wrong TransferSize, or a disconnect at a given bulk-IN transfer. The same
//! plan always produces the same bytes.

use crate::device::transport::Transport;
use crate::device::transport::usbtmc::control::ControlRequest;
use crate::device::transport::usbtmc::header::{HEADER_LEN, Header, MsgId};
use crate::device::transport::usbtmc::{Endpoints, UsbBulk};
use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// One scripted misbehaviour of a byte stream. Commands are counted from 1 (the first command
/// line the instrument receives); bytes and writes from 0.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Fault {
    /// The connection drops once `at_byte` bytes have been read; every later call fails.
    DropAtByte(u64),
    /// The connection drops at write call number `nth` (counting from 0), which fails.
    DropAtWrite(usize),
    /// `count` bytes starting at `at_byte` never arrive: a block cut short.
    Truncate { at_byte: u64, count: usize },
    /// `count` bytes starting at `at_byte` are replaced by seeded garbage.
    Garbage {
        at_byte: u64,
        count: usize,
        seed: u64,
    },
    /// The `len` bytes starting at `at_byte` arrive twice in a row: a repeated frame.
    Repeat { at_byte: u64, len: usize },
    /// From `at_byte` on the device is silent: every read times out.
    Stall { at_byte: u64 },
    /// Every read waits `delay` first and returns at most `max_bytes` bytes.
    Slow { delay: Duration, max_bytes: usize },
    /// The instrument hangs up when command `n` arrives (it never sees it): reads see the end
    /// of the stream, as a socket the peer closed, and writes fail.
    HangUpAtCommand(usize),
    /// Command `n` is never answered, nor anything after it.
    SilentFromCommand(usize),
    /// The reply to command `n` is replaced by a line of `0xFE` bytes (at most 64).
    GarbledReply(usize),
    /// The reply to command `n` is sent twice.
    RepeatedReply(usize),
    /// The reply to command `n` is cut in half, then silence.
    HalvedReply(usize),
    /// The block header (`#N...`) of the reply to command `n` claims `delta` more bytes than
    /// follow (fewer when negative).
    MisstatedBlockLength { command: usize, delta: i64 },
}

impl Fault {
    fn at_byte(&self) -> Option<u64> {
        match self {
            Fault::DropAtByte(at)
            | Fault::Truncate { at_byte: at, .. }
            | Fault::Garbage { at_byte: at, .. }
            | Fault::Repeat { at_byte: at, .. }
            | Fault::Stall { at_byte: at } => Some(*at),
            _ => None,
        }
    }

    /// The command this fault is positioned at, for the faults counted in commands.
    fn at_command(&self) -> Option<usize> {
        match *self {
            Fault::HangUpAtCommand(n)
            | Fault::SilentFromCommand(n)
            | Fault::GarbledReply(n)
            | Fault::RepeatedReply(n)
            | Fault::HalvedReply(n)
            | Fault::MisstatedBlockLength { command: n, .. } => Some(n),
            _ => None,
        }
    }
}

/// A deterministic byte generator for garbage (SplitMix64).
fn garbage(seed: u64, count: usize) -> Vec<u8> {
    let mut state = seed;
    (0..count)
        .map(|_| {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            (z ^ (z >> 31)) as u8
        })
        .collect()
}

/// `reply` with the count of its first `#N...` block header changed by `delta`, at the same
/// width; a reply without a well-formed header is returned as it was.
fn misstate_block_length(reply: &[u8], delta: i64) -> Vec<u8> {
    let header = reply.iter().position(|&b| b == b'#').and_then(|at| {
        let digits = usize::from(reply.get(at + 1)?.checked_sub(b'0')?);
        let field = std::str::from_utf8(reply.get(at + 2..at + 2 + digits)?).ok()?;
        Some((at, digits, field.parse::<i64>().ok()?))
    });
    let Some((at, digits, count)) = header else {
        return reply.to_vec();
    };
    let claimed = (count + delta).max(0);
    let mut out = reply[..at + 2].to_vec();
    out.extend(format!("{claimed:0digits$}").bytes());
    out.extend_from_slice(&reply[at + 2 + digits..]);
    out
}

/// What the faults counted in commands keep: the instrument's answers, faults applied, waiting
/// for the host; the command line being received; and whether the instrument has gone.
#[derive(Default)]
struct CommandFaults {
    commands: usize,
    line: Vec<u8>,
    answers: VecDeque<u8>,
    hung_up: bool,
    silent: bool,
}

/// Any transport, misbehaving as its plan says.
pub struct FaultyTransport<T> {
    inner: T,
    plan: Vec<(Fault, bool)>,
    /// Bytes pulled from the source so far.
    position: u64,
    /// Bytes ready for the host (garbage, repeats) before reading the source again.
    ready: VecDeque<u8>,
    writes: usize,
    dropped: Option<String>,
    /// Present when the plan counts commands: then every reply passes through it first.
    per_command: Option<CommandFaults>,
    fired: Arc<AtomicBool>,
    /// The link's name for messages.
    name: String,
}

/// The device-side variant: the same faults wrapped around an instrument's `Read + Write`
/// (positions count the bytes the instrument produces), so they happen behind USBTMC
/// framing or a mock server's socket.
pub type FaultyInstrument<D> = FaultyTransport<D>;

impl<T: Transport> FaultyTransport<T> {
    /// Wrap the host side of a link.
    pub fn new(inner: T, plan: impl IntoIterator<Item = Fault>) -> Self {
        let name = inner.describe();
        Self::with_name(inner, name, plan)
    }
}

impl<T: Read + Write> FaultyTransport<T> {
    /// Wrap any byte pipe, an instrument's side included; `name` appears in messages. Faults
    /// counted in commands need the instrument's side of an in-process link, whose reply is
    /// complete as soon as its command has been written.
    pub fn with_name(
        inner: T,
        name: impl Into<String>,
        plan: impl IntoIterator<Item = Fault>,
    ) -> Self {
        let plan: Vec<(Fault, bool)> = plan.into_iter().map(|fault| (fault, false)).collect();
        let per_command = plan
            .iter()
            .any(|(fault, _)| fault.at_command().is_some())
            .then(CommandFaults::default);
        FaultyTransport {
            inner,
            plan,
            position: 0,
            ready: VecDeque::new(),
            writes: 0,
            dropped: None,
            per_command,
            fired: Arc::new(AtomicBool::new(false)),
            name: name.into(),
        }
    }

    pub fn inner(&self) -> &T {
        &self.inner
    }

    pub fn inner_mut(&mut self) -> &mut T {
        &mut self.inner
    }

    /// Turns true once a fault has changed what the host sees (a drop, a stall, an altered
    /// reply); a handle, so it can still be read after the link went into a driver.
    pub fn fired(&self) -> Arc<AtomicBool> {
        self.fired.clone()
    }

    fn mark_fired(&self) {
        self.fired.store(true, Ordering::Relaxed);
    }

    fn dropped_error(&self, why: &str) -> io::Error {
        io::Error::new(
            io::ErrorKind::ConnectionAborted,
            format!(
                "{}: the connection dropped ({why}, injected fault)",
                self.name
            ),
        )
    }

    fn hung_up_error(&self, command: usize) -> io::Error {
        io::Error::new(
            io::ErrorKind::BrokenPipe,
            format!(
                "{}: the instrument hung up at command {command} (injected fault)",
                self.name
            ),
        )
    }

    /// Read from what the host's bytes come from: the instrument's answers when the plan
    /// counts commands (an empty queue is a silent instrument), else the wrapped pipe.
    fn read_source(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let Some(commands) = &mut self.per_command else {
            return self.inner.read(buf);
        };
        if commands.hung_up {
            return Ok(0);
        }
        if commands.answers.is_empty() {
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                format!("{}: nothing to send", self.name),
            ));
        }
        let n = buf.len().min(commands.answers.len());
        for (slot, byte) in buf.iter_mut().zip(commands.answers.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }

    /// A whole command line has arrived: pass it on (unless the instrument hangs up at it),
    /// take the instrument's whole reply, and queue it as the faults at this command say.
    fn answer_command(&mut self) -> io::Result<()> {
        let Some(commands) = &mut self.per_command else {
            return Ok(());
        };
        commands.commands += 1;
        let n = commands.commands;
        let line = std::mem::take(&mut commands.line);
        let at_n: Vec<Fault> = self
            .plan
            .iter()
            .filter(|(fault, _)| fault.at_command() == Some(n))
            .map(|(fault, _)| fault.clone())
            .collect();
        if at_n.contains(&Fault::HangUpAtCommand(n)) {
            commands.hung_up = true;
            self.fired.store(true, Ordering::Relaxed);
            return Err(self.hung_up_error(n));
        }
        self.inner.write_all(&line)?;
        let mut reply = Vec::new();
        let mut buf = [0u8; 65536];
        loop {
            match self.inner.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(k) => reply.extend_from_slice(&buf[..k]),
            }
        }
        if commands.silent {
            return Ok(());
        }
        let original = reply.clone();
        for fault in at_n {
            reply = match fault {
                Fault::SilentFromCommand(_) => {
                    commands.silent = true;
                    self.fired.store(true, Ordering::Relaxed);
                    return Ok(());
                }
                Fault::GarbledReply(_) if !reply.is_empty() => {
                    let mut line = vec![0xfe; reply.len().min(64)];
                    line.push(b'\n');
                    line
                }
                Fault::RepeatedReply(_) => [reply.clone(), reply].concat(),
                Fault::HalvedReply(_) if !reply.is_empty() => {
                    commands.silent = true;
                    reply[..reply.len() / 2].to_vec()
                }
                Fault::MisstatedBlockLength { delta, .. } => misstate_block_length(&reply, delta),
                _ => reply,
            };
        }
        if reply != original {
            self.fired.store(true, Ordering::Relaxed);
        }
        commands.answers.extend(reply);
        Ok(())
    }

    /// Write with the faults counted in commands: line by line, each answered at its newline.
    fn write_commands(&mut self, buf: &[u8]) -> io::Result<usize> {
        for &byte in buf {
            let Some(commands) = &mut self.per_command else {
                break;
            };
            if commands.hung_up {
                let at = commands.commands;
                return Err(self.hung_up_error(at));
            }
            commands.line.push(byte);
            if byte == b'\n' {
                self.answer_command()?;
            }
        }
        Ok(buf.len())
    }

    /// Pull exactly up to `count` bytes from the source, fewer if it runs dry or times out.
    fn pull(&mut self, count: usize) -> io::Result<Vec<u8>> {
        let mut bytes = vec![0u8; count];
        let mut filled = 0;
        while filled < count {
            match self.read_source(&mut bytes[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                // A silent device ends the stretch early; the cut is then shorter.
                Err(e) if e.kind() == io::ErrorKind::TimedOut => break,
                Err(e) => return Err(e),
            }
        }
        bytes.truncate(filled);
        self.position += filled as u64;
        Ok(bytes)
    }

    /// Fire the faults positioned in bytes that begin at the current position. Returns an
    /// error for a drop or a stall.
    fn fire_faults_here(&mut self) -> io::Result<()> {
        for index in 0..self.plan.len() {
            let (fault, fired) = self.plan[index].clone();
            if fired || fault.at_byte() != Some(self.position) {
                continue;
            }
            self.mark_fired();
            match fault {
                Fault::DropAtByte(at) => {
                    self.plan[index].1 = true;
                    let why = format!("after {at} bytes of reply");
                    self.dropped = Some(why.clone());
                    return Err(self.dropped_error(&why));
                }
                Fault::Stall { .. } => {
                    return Err(io::Error::new(
                        io::ErrorKind::TimedOut,
                        format!(
                            "{}: read timed out (the device stalled, injected fault)",
                            self.name
                        ),
                    ));
                }
                Fault::Truncate { count, .. } => {
                    self.plan[index].1 = true;
                    self.pull(count)?;
                }
                Fault::Garbage { count, seed, .. } => {
                    self.plan[index].1 = true;
                    let real = self.pull(count)?;
                    self.ready.extend(garbage(seed, real.len()));
                }
                Fault::Repeat { len, .. } => {
                    self.plan[index].1 = true;
                    let frame = self.pull(len)?;
                    self.ready.extend(frame.iter().copied());
                    self.ready.extend(frame);
                }
                _ => {}
            }
            // A fault that consumed bytes may have moved us onto the next one's position.
            if !self.ready.is_empty() {
                return Ok(());
            }
        }
        Ok(())
    }

    /// Where the next positioned fault starts, so a read never runs past it.
    fn next_boundary(&self) -> Option<u64> {
        self.plan
            .iter()
            .filter(|(fault, fired)| !fired || matches!(fault, Fault::Stall { .. }))
            .filter_map(|(fault, _)| fault.at_byte())
            .filter(|&at| at > self.position)
            .min()
    }

    fn slow(&self) -> Option<(Duration, usize)> {
        self.plan.iter().find_map(|(fault, _)| match fault {
            Fault::Slow { delay, max_bytes } => Some((*delay, (*max_bytes).max(1))),
            _ => None,
        })
    }
}

impl<T: Read + Write> Read for FaultyTransport<T> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if let Some(why) = &self.dropped {
            return Err(self.dropped_error(&why.clone()));
        }
        if buf.is_empty() {
            return Ok(0);
        }
        let mut limit = buf.len();
        if let Some((delay, max_bytes)) = self.slow() {
            if !delay.is_zero() {
                std::thread::sleep(delay);
            }
            limit = limit.min(max_bytes);
        }
        if self.ready.is_empty() {
            self.fire_faults_here()?;
        }
        if !self.ready.is_empty() {
            let n = limit.min(self.ready.len());
            for (slot, byte) in buf.iter_mut().zip(self.ready.drain(..n)) {
                *slot = byte;
            }
            return Ok(n);
        }
        if let Some(boundary) = self.next_boundary() {
            limit = limit.min((boundary - self.position) as usize);
        }
        let n = self.read_source(&mut buf[..limit])?;
        self.position += n as u64;
        Ok(n)
    }
}

impl<T: Read + Write> Write for FaultyTransport<T> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if let Some(why) = &self.dropped {
            return Err(self.dropped_error(&why.clone()));
        }
        let nth = self.writes;
        self.writes += 1;
        if self
            .plan
            .iter()
            .any(|(fault, _)| *fault == Fault::DropAtWrite(nth))
        {
            self.mark_fired();
            let why = format!("while sending write number {nth}");
            self.dropped = Some(why.clone());
            return Err(self.dropped_error(&why));
        }
        if self.per_command.is_some() {
            return self.write_commands(buf);
        }
        self.inner.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        if let Some(why) = &self.dropped {
            return Err(self.dropped_error(&why.clone()));
        }
        self.inner.flush()
    }
}

impl<T: Transport> Transport for FaultyTransport<T> {
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        self.inner.set_timeout(timeout)
    }
    fn lines_may_share_a_write(&self) -> bool {
        self.inner.lines_may_share_a_write()
    }
    fn timeout(&self) -> Duration {
        self.inner.timeout()
    }
    fn clear(&mut self) -> io::Result<()> {
        if let Some(why) = &self.dropped {
            return Err(self.dropped_error(&why.clone()));
        }
        self.ready.clear();
        self.inner.clear()
    }
    fn describe(&self) -> String {
        self.inner.describe()
    }
}

/// One scripted misbehaviour of a USBTMC device, counted in reply transfers (`nth_reply`
/// from 0: the reply to the host's first REQUEST_DEV_DEP_MSG_IN after the wrapper was made).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BulkFault {
    /// The reply header carries another (valid-looking) bTag.
    WrongTag { nth_reply: usize },
    /// The reply header's ~bTag is not the complement of its bTag.
    BrokenTagCheck { nth_reply: usize },
    /// TransferSize is changed by `delta` bytes (the payload stays as it was).
    WrongLength { nth_reply: usize, delta: i64 },
    /// The reply header has the MsgID of a command (1) instead of 2.
    WrongMsgId { nth_reply: usize },
    /// The device disconnects at the start of that reply.
    Disconnect { nth_reply: usize },
}

/// A USBTMC backend whose replies are corrupted as the plan says.
pub struct FaultyBulk<B> {
    inner: B,
    plan: Vec<BulkFault>,
    requests_seen: usize,
    /// The reply whose header the next bulk-IN transfer carries.
    header_due: Option<usize>,
    disconnected: bool,
}

impl<B: UsbBulk> FaultyBulk<B> {
    pub fn new(inner: B, plan: impl IntoIterator<Item = BulkFault>) -> Self {
        FaultyBulk {
            inner,
            plan: plan.into_iter().collect(),
            requests_seen: 0,
            header_due: None,
            disconnected: false,
        }
    }

    pub fn inner(&self) -> &B {
        &self.inner
    }

    pub fn inner_mut(&mut self) -> &mut B {
        &mut self.inner
    }

    fn disconnected_error() -> io::Error {
        io::Error::new(
            io::ErrorKind::NotConnected,
            "the device was disconnected (injected fault)",
        )
    }

    fn corrupt_header(&self, reply: usize, bytes: &mut [u8]) {
        for fault in &self.plan {
            match *fault {
                BulkFault::WrongTag { nth_reply } if nth_reply == reply => {
                    let tag = if bytes[1] == 255 { 1 } else { bytes[1] + 1 };
                    bytes[1] = tag;
                    bytes[2] = !tag;
                }
                BulkFault::BrokenTagCheck { nth_reply } if nth_reply == reply => {
                    bytes[2] ^= 0x5A;
                }
                BulkFault::WrongLength { nth_reply, delta } if nth_reply == reply => {
                    let size = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
                    let changed = (i64::from(size) + delta).clamp(0, i64::from(u32::MAX)) as u32;
                    bytes[4..8].copy_from_slice(&changed.to_le_bytes());
                }
                BulkFault::WrongMsgId { nth_reply } if nth_reply == reply => {
                    bytes[0] = MsgId::DevDepMsgOut.code();
                }
                _ => {}
            }
        }
    }
}

impl<B: UsbBulk> UsbBulk for FaultyBulk<B> {
    fn bulk_out(&mut self, data: &[u8], timeout: Duration) -> io::Result<()> {
        if self.disconnected {
            return Err(Self::disconnected_error());
        }
        if let Ok(header) = Header::decode(data) {
            if header.msg_id == MsgId::DevDepMsgIn {
                self.header_due = Some(self.requests_seen);
                self.requests_seen += 1;
            }
        }
        self.inner.bulk_out(data, timeout)
    }

    fn bulk_in(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if self.disconnected {
            return Err(Self::disconnected_error());
        }
        if let Some(reply) = self.header_due {
            if self
                .plan
                .contains(&BulkFault::Disconnect { nth_reply: reply })
            {
                self.disconnected = true;
                return Err(Self::disconnected_error());
            }
        }
        let n = self.inner.bulk_in(buf, timeout)?;
        if n >= HEADER_LEN {
            if let Some(reply) = self.header_due.take() {
                self.corrupt_header(reply, &mut buf[..HEADER_LEN]);
            }
        }
        Ok(n)
    }

    fn control_in(&mut self, request: ControlRequest, timeout: Duration) -> io::Result<Vec<u8>> {
        if self.disconnected {
            return Err(Self::disconnected_error());
        }
        self.inner.control_in(request, timeout)
    }

    fn clear_halt(&mut self, endpoint: u8) -> io::Result<()> {
        if self.disconnected {
            return Err(Self::disconnected_error());
        }
        self.inner.clear_halt(endpoint)
    }

    fn max_packet_size(&self) -> usize {
        self.inner.max_packet_size()
    }

    fn endpoints(&self) -> Endpoints {
        self.inner.endpoints()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::transport::memory::MemoryTransport;
    use crate::device::transport::tcp::TcpTransport;
    use crate::device::transport::usbtmc::header::HeaderError;
    use crate::device::transport::usbtmc::{DeviceError, UsbtmcError, UsbtmcTransport};
    use crate::test_support::emulated_usbtmc::{EmulatedConfig, EmulatedUsbtmc};
    use crate::test_support::scripted::ScriptedInstrument;
    use std::net::{Ipv4Addr, TcpListener};
    use std::time::Instant;

    /// An IEEE 488.2 block of 100 bytes as a scope sends it.
    fn block() -> Vec<u8> {
        let mut bytes = b"#3100".to_vec();
        bytes.extend((0..100u8).map(|i| i.wrapping_mul(37)));
        bytes.push(b'\n');
        bytes
    }

    fn memory_link(
        reply: &[u8],
        plan: Vec<Fault>,
    ) -> FaultyTransport<MemoryTransport<ScriptedInstrument>> {
        let mut instrument = ScriptedInstrument::new();
        instrument.queue_reply(reply.to_vec());
        FaultyTransport::new(MemoryTransport::new(instrument, "mock::faulty"), plan)
    }

    /// Read what arrives until the link times out or fails; the error is returned too.
    fn read_all(link: &mut impl Read) -> (Vec<u8>, io::Error) {
        let mut got = Vec::new();
        let mut buf = [0u8; 7];
        loop {
            match link.read(&mut buf) {
                Ok(n) => got.extend_from_slice(&buf[..n]),
                Err(e) => return (got, e),
            }
        }
    }

    #[test]
    fn no_faults_pass_bytes_unchanged() {
        let mut link = memory_link(&block(), vec![]);
        let (got, end) = read_all(&mut link);
        assert_eq!(got, block());
        assert_eq!(end.kind(), io::ErrorKind::TimedOut);
    }

    #[test]
    fn drop_mid_reply_keeps_what_came_and_then_fails_every_call() {
        let mut link = memory_link(&block(), vec![Fault::DropAtByte(40)]);
        let (got, err) = read_all(&mut link);
        assert_eq!(got, block()[..40]);
        assert_eq!(err.kind(), io::ErrorKind::ConnectionAborted);
        assert!(
            err.to_string()
                .contains("mock::faulty: the connection dropped (after 40 bytes"),
            "{err}"
        );
        assert_eq!(
            link.write(b"*IDN?\n").unwrap_err().kind(),
            io::ErrorKind::ConnectionAborted
        );
        assert!(link.clear().is_err());
    }

    #[test]
    fn drop_before_any_reply_and_drop_at_a_write() {
        let mut link = memory_link(&block(), vec![Fault::DropAtByte(0)]);
        link.write_all(b":WAV:DATA?\n").unwrap();
        assert_eq!(
            link.read(&mut [0u8; 8]).unwrap_err().kind(),
            io::ErrorKind::ConnectionAborted
        );

        let mut link = memory_link(&block(), vec![Fault::DropAtWrite(1)]);
        link.write_all(b":WAV:SOUR CHAN1\n").unwrap();
        let err = link.write_all(b":WAV:DATA?\n").unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::ConnectionAborted);
        assert!(err.to_string().contains("write number 1"), "{err}");
        assert_eq!(link.inner().instrument().received, b":WAV:SOUR CHAN1\n");
    }

    #[test]
    fn truncated_block_loses_exactly_the_cut_bytes() {
        let mut link = memory_link(
            &block(),
            vec![Fault::Truncate {
                at_byte: 50,
                count: 30,
            }],
        );
        let (got, end) = read_all(&mut link);
        let mut expected = block()[..50].to_vec();
        expected.extend_from_slice(&block()[80..]);
        assert_eq!(got, expected);
        // A reader waiting for the 100 announced bytes gets a timeout, not a hang.
        assert_eq!(end.kind(), io::ErrorKind::TimedOut);
        let mut link = memory_link(
            &block(),
            vec![Fault::Truncate {
                at_byte: 50,
                count: 30,
            }],
        );
        let mut exact = vec![0u8; block().len()];
        assert_eq!(
            link.read_exact(&mut exact).unwrap_err().kind(),
            io::ErrorKind::TimedOut
        );
    }

    #[test]
    fn garbage_is_seeded_and_replaces_only_its_stretch() {
        let plan = vec![Fault::Garbage {
            at_byte: 1,
            count: 4,
            seed: 9,
        }];
        let (first, _) = read_all(&mut memory_link(&block(), plan.clone()));
        let (second, _) = read_all(&mut memory_link(&block(), plan));
        assert_eq!(first, second, "same seed, same bytes");
        assert_eq!(first.len(), block().len());
        assert_eq!(first[0], b'#');
        assert_ne!(first[1..5], block()[1..5]);
        assert_eq!(first[5..], block()[5..]);
        let (other_seed, _) = read_all(&mut memory_link(
            &block(),
            vec![Fault::Garbage {
                at_byte: 1,
                count: 4,
                seed: 10,
            }],
        ));
        assert_ne!(other_seed[1..5], first[1..5]);
    }

    #[test]
    fn repeated_frame_arrives_twice() {
        let (got, _) = read_all(&mut memory_link(
            &block(),
            vec![Fault::Repeat {
                at_byte: 5,
                len: 10,
            }],
        ));
        let mut expected = block()[..15].to_vec();
        expected.extend_from_slice(&block()[5..]);
        assert_eq!(got, expected);
    }

    #[test]
    fn stall_times_out_at_its_byte_and_keeps_timing_out() {
        let mut link = memory_link(&block(), vec![Fault::Stall { at_byte: 20 }]);
        let (got, err) = read_all(&mut link);
        assert_eq!(got, block()[..20]);
        assert_eq!(err.kind(), io::ErrorKind::TimedOut);
        assert!(err.to_string().contains("stalled"), "{err}");
        assert_eq!(
            link.read(&mut [0u8; 4]).unwrap_err().kind(),
            io::ErrorKind::TimedOut
        );
    }

    #[test]
    fn slow_answers_arrive_intact_in_small_pieces() {
        let mut link = memory_link(
            &block(),
            vec![Fault::Slow {
                delay: Duration::from_millis(1),
                max_bytes: 3,
            }],
        );
        let mut largest = 0;
        let mut got = Vec::new();
        let mut buf = [0u8; 64];
        let started = Instant::now();
        while let Ok(n) = link.read(&mut buf) {
            largest = largest.max(n);
            got.extend_from_slice(&buf[..n]);
        }
        assert_eq!(got, block());
        assert_eq!(largest, 3);
        // 106 bytes in pieces of 3 with 1 ms before each: at least 36 ms.
        assert!(started.elapsed() >= Duration::from_millis(36));
    }

    #[test]
    fn faults_act_the_same_over_a_real_tcp_socket() {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        let server = std::thread::spawn(move || {
            let (mut socket, _) = listener.accept().unwrap();
            socket.write_all(&block()).unwrap();
            // Keep the socket open until the client is done.
            let _ = socket.read(&mut [0u8; 1]);
        });
        let host = crate::device::resource::Host::Ip(Ipv4Addr::LOCALHOST.into());
        let tcp = TcpTransport::connect(&host, port, Duration::from_millis(200)).unwrap();
        let mut link = FaultyTransport::new(
            tcp,
            vec![
                Fault::Truncate {
                    at_byte: 10,
                    count: 5,
                },
                Fault::DropAtByte(60),
            ],
        );
        let (got, err) = read_all(&mut link);
        let mut expected = block()[..10].to_vec();
        expected.extend_from_slice(&block()[15..60]);
        assert_eq!(got, expected);
        assert_eq!(err.kind(), io::ErrorKind::ConnectionAborted);
        assert!(err.to_string().contains("TCPIP0::127.0.0.1::"), "{err}");
        drop(link);
        server.join().unwrap();
    }

    type FaultyUsb = UsbtmcTransport<FaultyBulk<EmulatedUsbtmc<ScriptedInstrument>>>;

    fn usb_link(plan: Vec<BulkFault>) -> FaultyUsb {
        let device = EmulatedUsbtmc::new(ScriptedInstrument::new(), EmulatedConfig::default());
        UsbtmcTransport::open(
            FaultyBulk::new(device, plan),
            "USB0::0x1AB1::0x04CE::FAULTY::INSTR",
            Duration::from_millis(100),
        )
        .unwrap()
    }

    fn usb_query(link: &mut FaultyUsb, reply: &[u8]) -> io::Result<Vec<u8>> {
        link.backend_mut()
            .inner_mut()
            .instrument_mut()
            .queue_reply(reply.to_vec());
        link.write_all(b":WAV:DATA?\n")?;
        link.read_message(1 << 20)
    }

    fn usbtmc_error(err: &io::Error) -> &UsbtmcError {
        assert_eq!(err.kind(), io::ErrorKind::InvalidData, "{err}");
        &err.get_ref()
            .and_then(|inner| inner.downcast_ref::<DeviceError>())
            .unwrap_or_else(|| panic!("not a USBTMC device error: {err}"))
            .error
    }

    #[test]
    fn usbtmc_wrong_tag_is_refused_then_the_link_recovers() {
        let mut link = usb_link(vec![BulkFault::WrongTag { nth_reply: 0 }]);
        let err = usb_query(&mut link, &block()).unwrap_err();
        assert!(matches!(
            usbtmc_error(&err),
            UsbtmcError::Header(HeaderError::WrongTag { .. })
        ));
        assert!(
            err.to_string()
                .contains("FAULTY::INSTR: USBTMC reply carries bTag"),
            "{err}"
        );
        assert!(err.to_string().contains("the device was cleared"), "{err}");
        assert_eq!(usb_query(&mut link, &block()).unwrap(), block());
    }

    #[test]
    fn usbtmc_broken_tag_check_and_wrong_msgid_are_refused() {
        let mut link = usb_link(vec![BulkFault::BrokenTagCheck { nth_reply: 0 }]);
        let err = usb_query(&mut link, &block()).unwrap_err();
        assert!(matches!(
            usbtmc_error(&err),
            UsbtmcError::Header(HeaderError::TagCheck { .. })
        ));
        let mut link = usb_link(vec![BulkFault::WrongMsgId { nth_reply: 0 }]);
        let err = usb_query(&mut link, &block()).unwrap_err();
        assert!(matches!(
            usbtmc_error(&err),
            UsbtmcError::Header(HeaderError::WrongMsgId { .. })
        ));
    }

    #[test]
    fn usbtmc_wrong_lengths_are_refused() {
        // Announces more than the host asked for.
        let mut link = usb_link(vec![BulkFault::WrongLength {
            nth_reply: 0,
            delta: 1 << 21,
        }]);
        let err = usb_query(&mut link, &block()).unwrap_err();
        assert!(matches!(
            usbtmc_error(&err),
            UsbtmcError::Header(HeaderError::TooLong { .. })
        ));
        // Announces more than it sends.
        let mut link = usb_link(vec![BulkFault::WrongLength {
            nth_reply: 0,
            delta: 40,
        }]);
        let err = usb_query(&mut link, &block()).unwrap_err();
        assert!(
            matches!(
                usbtmc_error(&err),
                UsbtmcError::ShortReply { announced: 146, .. }
            ),
            "{err}"
        );
        // Announces less than it sends.
        let mut link = usb_link(vec![BulkFault::WrongLength {
            nth_reply: 0,
            delta: -40,
        }]);
        let err = usb_query(&mut link, &block()).unwrap_err();
        assert!(
            matches!(
                usbtmc_error(&err),
                UsbtmcError::ExtraData { announced: 66, .. }
            ),
            "{err}"
        );
        assert_eq!(usb_query(&mut link, &block()).unwrap(), block());
    }

    #[test]
    fn usbtmc_disconnect_is_an_error_on_every_later_call() {
        let mut link = usb_link(vec![BulkFault::Disconnect { nth_reply: 1 }]);
        assert_eq!(usb_query(&mut link, b"1\n").unwrap(), b"1\n");
        let err = usb_query(&mut link, &block()).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::NotConnected, "{err}");
        assert!(err.to_string().contains("disconnected"), "{err}");
        assert!(usb_query(&mut link, &block()).is_err());
        assert!(link.clear().is_err());
    }

    #[test]
    fn device_side_faults_happen_behind_usbtmc_framing() {
        let mut instrument = ScriptedInstrument::new();
        instrument.queue_reply(block());
        let faulty = FaultyInstrument::with_name(
            instrument,
            "emulated scope",
            vec![Fault::Stall { at_byte: 0 }],
        );
        let device = EmulatedUsbtmc::new(faulty, EmulatedConfig::default());
        let mut link = UsbtmcTransport::open(
            device,
            "USB0::0x1AB1::0x04CE::STALL::INSTR",
            Duration::from_millis(50),
        )
        .unwrap();
        link.write_all(b":WAV:DATA?\n").unwrap();
        let err = link.read(&mut [0u8; 64]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::TimedOut, "{err}");
        assert!(
            err.to_string().contains("aborted and the device cleared"),
            "{err}"
        );

        let mut instrument = ScriptedInstrument::new();
        instrument.queue_reply(block());
        let faulty =
            FaultyInstrument::with_name(instrument, "emulated scope", vec![Fault::DropAtByte(0)]);
        let device = EmulatedUsbtmc::new(faulty, EmulatedConfig::default());
        let mut link = UsbtmcTransport::open(
            device,
            "USB0::0x1AB1::0x04CE::DROP::INSTR",
            Duration::from_millis(50),
        )
        .unwrap();
        link.write_all(b":WAV:DATA?\n").unwrap();
        let err = link.read(&mut [0u8; 64]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::ConnectionAborted, "{err}");
        assert!(
            err.to_string()
                .contains("emulated scope: the connection dropped"),
            "{err}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn faults_act_the_same_over_a_serial_pseudo_terminal() {
        use crate::device::resource::SerialSettings;
        use crate::device::transport::serial::SerialTransport;
        use serialport::SerialPort;
        let (mut instrument, terminal) = serialport::TTYPort::pair().unwrap();
        let path = terminal.name().unwrap();
        let serial =
            SerialTransport::open(&path, SerialSettings::default(), Duration::from_millis(100))
                .unwrap();
        drop(terminal);
        instrument.write_all(&block()).unwrap();
        let mut link = FaultyTransport::new(
            serial,
            vec![Fault::Repeat { at_byte: 0, len: 5 }, Fault::DropAtByte(50)],
        );
        let (got, err) = read_all(&mut link);
        let mut expected = block()[..5].to_vec();
        expected.extend_from_slice(&block()[..50]);
        assert_eq!(got, expected);
        assert_eq!(err.kind(), io::ErrorKind::ConnectionAborted);
        assert!(err.to_string().contains("ASRL/dev/"), "{err}");
    }

    #[test]
    fn byte_faults_work_over_usbtmc_too() {
        let device = EmulatedUsbtmc::new(ScriptedInstrument::new(), EmulatedConfig::default());
        let usb = UsbtmcTransport::open(
            device,
            "USB0::0x1AB1::0x04CE::X::INSTR",
            Duration::from_millis(50),
        )
        .unwrap();
        let mut link = FaultyTransport::new(usb, vec![Fault::DropAtByte(30)]);
        link.inner_mut()
            .backend_mut()
            .instrument_mut()
            .queue_reply(block());
        link.write_all(b":WAV:DATA?\n").unwrap();
        let (got, err) = read_all(&mut link);
        assert_eq!(got, block()[..30]);
        assert_eq!(err.kind(), io::ErrorKind::ConnectionAborted);
    }

    /// The host side of a link to a scripted instrument that answers `*IDN?` with `reply`
    /// and everything else with a 100-byte block, behind faults counted in commands.
    fn per_command_link(plan: Vec<Fault>) -> MemoryTransport<FaultyInstrument<Echo>> {
        MemoryTransport::new(
            FaultyInstrument::with_name(Echo::default(), "mock::faulty", plan),
            "mock::faulty",
        )
    }

    /// An instrument whose whole answer is queued when a command line arrives, as a mock's is.
    #[derive(Default)]
    struct Echo {
        out: VecDeque<u8>,
    }

    impl Write for Echo {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if buf.starts_with(b"*IDN?") {
                self.out.extend(b"RIGOL,DS1054Z,X,1\n");
            } else if buf.ends_with(b"?\n") {
                self.out.extend(block());
            }
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    impl Read for Echo {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            if self.out.is_empty() {
                return Err(io::Error::new(io::ErrorKind::TimedOut, "nothing queued"));
            }
            let n = buf.len().min(self.out.len());
            for (slot, byte) in buf.iter_mut().zip(self.out.drain(..n)) {
                *slot = byte;
            }
            Ok(n)
        }
    }

    /// Send `commands` (one line each) and read until the link times out or ends.
    fn converse(link: &mut impl Transport, commands: &[&[u8]]) -> (Vec<u8>, Option<io::Error>) {
        for command in commands {
            if let Err(e) = link.write_all(command) {
                return (Vec::new(), Some(e));
            }
        }
        let mut got = Vec::new();
        let mut buf = [0u8; 7];
        loop {
            match link.read(&mut buf) {
                Ok(0) => return (got, None),
                Ok(n) => got.extend_from_slice(&buf[..n]),
                Err(e) => return (got, Some(e)),
            }
        }
    }

    #[test]
    fn faults_at_a_command_act_on_that_reply_only() {
        let idn = b"RIGOL,DS1054Z,X,1\n".to_vec();
        let both: [&[u8]; 2] = [b"*IDN?\n", b":WAV:DATA?\n"];
        let (clean, _) = converse(&mut per_command_link(vec![]), &both);
        assert_eq!(clean, [idn.clone(), block()].concat());

        let (got, _) = converse(&mut per_command_link(vec![Fault::RepeatedReply(1)]), &both);
        assert_eq!(got, [idn.clone(), idn.clone(), block()].concat());

        let (got, _) = converse(&mut per_command_link(vec![Fault::GarbledReply(1)]), &both);
        assert_eq!(got[..idn.len()], vec![0xfe; idn.len()][..]);
        assert_eq!(got[idn.len()..], [b"\n".to_vec(), block()].concat()[..]);

        // Half of the block, then nothing: the reader times out.
        let (got, end) = converse(&mut per_command_link(vec![Fault::HalvedReply(2)]), &both);
        assert_eq!(
            got,
            [idn.clone(), block()[..block().len() / 2].to_vec()].concat()
        );
        assert_eq!(end.unwrap().kind(), io::ErrorKind::TimedOut);

        let (got, _) = converse(
            &mut per_command_link(vec![Fault::SilentFromCommand(2)]),
            &both,
        );
        assert_eq!(got, idn);

        let plan = vec![Fault::MisstatedBlockLength {
            command: 2,
            delta: 7,
        }];
        let (got, _) = converse(&mut per_command_link(plan), &both);
        assert_eq!(got[idn.len()..idn.len() + 5], *b"#3107");
        assert_eq!(got[idn.len() + 5..], block()[5..]);
    }

    #[test]
    fn a_hang_up_at_a_command_ends_the_stream_and_fails_every_write() {
        let mut link = per_command_link(vec![Fault::HangUpAtCommand(2)]);
        let fired = link.instrument().fired();
        let (got, end) = converse(&mut link, &[b"*IDN?\n"]);
        assert_eq!(got, b"RIGOL,DS1054Z,X,1\n");
        assert_eq!(end.unwrap().kind(), io::ErrorKind::TimedOut);
        assert!(!fired.load(Ordering::Relaxed));
        let err = link.write_all(b":WAV:DATA?\n").unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::BrokenPipe);
        assert!(
            err.to_string()
                .contains("mock::faulty: the instrument hung up at command 2")
        );
        assert!(fired.load(Ordering::Relaxed));
        // The peer is gone: reads see the end of the stream, writes keep failing.
        assert_eq!(link.read(&mut [0u8; 8]).unwrap(), 0);
        assert!(link.write_all(b"*IDN?\n").is_err());
    }

    #[test]
    fn faults_in_bytes_act_on_the_stream_after_faults_in_commands() {
        // The first reply is sent twice; 30 bytes into what the host reads, the link drops.
        let plan = vec![Fault::RepeatedReply(1), Fault::DropAtByte(30)];
        let (got, end) = converse(&mut per_command_link(plan), &[b"*IDN?\n"]);
        let idn = b"RIGOL,DS1054Z,X,1\n";
        assert_eq!(got, [&idn[..], &idn[..12]].concat());
        assert_eq!(end.unwrap().kind(), io::ErrorKind::ConnectionAborted);
    }

    #[test]
    fn a_reply_without_a_block_header_keeps_its_length_claim() {
        for reply in [&b"1\n"[..], b"#", b"#9", b"#x12", b"#3ab", b""] {
            assert_eq!(misstate_block_length(reply, 7), reply);
        }
        assert_eq!(misstate_block_length(b"#210ab", -20), b"#200ab");
    }
}
