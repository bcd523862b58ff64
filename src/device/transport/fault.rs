//! Fault injection: wrappers that make a working link misbehave in scripted, deterministic
//! ways, so tests can show every fault ends in a clear error and never a panic or a hang.
//!
//! [`FaultyTransport`] wraps any [`Transport`] and acts on the byte stream the host reads
//! (positions count every byte the wrapped transport has produced since the link was made):
//! drop the connection at a byte or at a write, cut bytes out of a reply (a truncated block),
//! overwrite bytes with seeded garbage, deliver a stretch twice (a repeated frame), stall
//! (every read times out), or answer slowly. [`FaultyBulk`] wraps a USBTMC [`UsbBulk`] backend
//! and corrupts reply headers: a wrong bTag, a broken ~bTag, a wrong TransferSize, or a
//! disconnect at a given bulk-IN transfer. The same plan always produces the same bytes.

use super::Transport;
use super::usbtmc::control::ControlRequest;
use super::usbtmc::header::{HEADER_LEN, Header, MsgId};
use super::usbtmc::{Endpoints, UsbBulk};
use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::time::Duration;

/// One scripted misbehaviour of a byte stream.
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
}

impl Fault {
    fn at_byte(&self) -> Option<u64> {
        match self {
            Fault::DropAtByte(at)
            | Fault::Truncate { at_byte: at, .. }
            | Fault::Garbage { at_byte: at, .. }
            | Fault::Repeat { at_byte: at, .. }
            | Fault::Stall { at_byte: at } => Some(*at),
            Fault::DropAtWrite(_) | Fault::Slow { .. } => None,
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

/// Any transport, misbehaving as its plan says.
pub struct FaultyTransport<T> {
    inner: T,
    plan: Vec<(Fault, bool)>,
    /// Bytes pulled from `inner` so far.
    position: u64,
    /// Bytes ready for the host (garbage, repeats) before reading `inner` again.
    ready: VecDeque<u8>,
    writes: usize,
    dropped: Option<String>,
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
    /// Wrap any byte pipe, an instrument's side included; `name` appears in messages.
    pub fn with_name(
        inner: T,
        name: impl Into<String>,
        plan: impl IntoIterator<Item = Fault>,
    ) -> Self {
        FaultyTransport {
            inner,
            plan: plan.into_iter().map(|fault| (fault, false)).collect(),
            position: 0,
            ready: VecDeque::new(),
            writes: 0,
            dropped: None,
            name: name.into(),
        }
    }

    pub fn inner(&self) -> &T {
        &self.inner
    }

    pub fn inner_mut(&mut self) -> &mut T {
        &mut self.inner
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

    /// Pull exactly up to `count` bytes from `inner`, fewer if it runs dry or times out.
    fn pull(&mut self, count: usize) -> io::Result<Vec<u8>> {
        let mut bytes = vec![0u8; count];
        let mut filled = 0;
        while filled < count {
            match self.inner.read(&mut bytes[filled..]) {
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

    /// Fire the faults that begin at the current position. Returns an error for a drop or a
    /// stall.
    fn fire_faults_here(&mut self) -> io::Result<()> {
        for index in 0..self.plan.len() {
            let (fault, fired) = self.plan[index].clone();
            if fired || fault.at_byte() != Some(self.position) {
                continue;
            }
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
                Fault::DropAtWrite(_) | Fault::Slow { .. } => {}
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
            std::thread::sleep(delay);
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
        let n = self.inner.read(&mut buf[..limit])?;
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
            let why = format!("while sending write number {nth}");
            self.dropped = Some(why.clone());
            return Err(self.dropped_error(&why));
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
    use crate::device::transport::memory::{MemoryTransport, ScriptedInstrument};
    use crate::device::transport::tcp::TcpTransport;
    use crate::device::transport::usbtmc::emulated::{EmulatedConfig, EmulatedUsbtmc};
    use crate::device::transport::usbtmc::header::HeaderError;
    use crate::device::transport::usbtmc::{DeviceError, UsbtmcError, UsbtmcTransport};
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
}
