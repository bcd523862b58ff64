//! An emulated USBTMC device in memory: an instrument-side `Read + Write` behind real USBTMC
//! framing, as a [`UsbBulk`] backend, so the host code of
//! [`UsbtmcTransport`](crate::device::transport::usbtmc::UsbtmcTransport) runs for real in
//! tests and the mock instruments can be reached "over USB".
//!
//! The device side parses the host's bulk-OUT headers (a command's payload goes to the
//! instrument, a REQUEST_DEV_DEP_MSG_IN is remembered), answers a request by framing what the
//! instrument has queued as a DEV_DEP_MSG_IN reply cut into packets of the configured maximum
//! size, and answers the class control requests (clear, abort, GET_CAPABILITIES,
//! READ_STATUS_BYTE). Quirks of real instruments can be switched on: the header sent in a
//! packet of its own, and no short packet ever (the reply padded to whole packets, as some
//! Rigol firmware does). Nothing waits: a read with nothing to send fails with `TimedOut` at
//! once, as a device that NAKs until the host's timeout would.
//!
//! A device clear discards what the USBTMC layer holds (partial commands, a reply not yet
//! read), not the instrument's own queue: a scripted instrument queues its answers ahead of
//! the queries, which a real output queue never does.

use crate::device::transport::usbtmc::control::{self, Capabilities, ControlRequest, Status};
use crate::device::transport::usbtmc::header::{HEADER_LEN, Header, MsgId, padding_len};
use crate::device::transport::usbtmc::{Endpoints, UsbBulk};
use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::time::Duration;

/// The largest command payload the emulated device buffers, like a real device's input buffer.
const MAX_COMMAND_BYTES: u32 = 16 << 20;
/// The most instrument output the emulated device holds ahead of the host's requests.
const MAX_OUTPUT_BYTES: usize = 256 << 20;

/// How the emulated device frames its replies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EmulatedConfig {
    /// wMaxPacketSize: 64 for full speed, 512 for high speed.
    pub max_packet_size: usize,
    /// Send each reply header in its own 12-byte packet.
    pub split_header: bool,
    /// Never end a reply with a short or zero-length packet: pad it with zeros to whole packets.
    pub no_short_packet: bool,
    /// What GET_CAPABILITIES answers.
    pub capabilities: Capabilities,
}

impl Default for EmulatedConfig {
    fn default() -> Self {
        EmulatedConfig {
            max_packet_size: 512,
            split_header: false,
            no_short_packet: false,
            capabilities: Capabilities {
                status_code: Status::Success.code(),
                usbtmc_version: 0x0100,
                usb488_version: 0x0100,
                usb4882: true,
                remote_local: true,
                trigger: true,
                scpi: true,
                service_request: true,
                remote_local_full: true,
                device_trigger: true,
                ..Capabilities::default()
            },
        }
    }
}

/// Counts of what the host did, for tests that check the host's recovery steps.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EmulatedLog {
    /// bRequest of every control request received, in order.
    pub control_requests: Vec<u8>,
    pub clear_halts: usize,
    pub triggers: usize,
    /// Command messages (DEV_DEP_MSG_OUT) received, and how many of them carried EOM.
    pub commands: usize,
    pub commands_with_eom: usize,
    /// bTag of every bulk-OUT header received, in order.
    pub tags: Vec<u8>,
}

/// Reply bytes queued on bulk-IN, kept in one buffer with the length of each packet, so a
/// megabyte reply is not two thousand allocations.
#[derive(Debug, Default)]
struct PacketQueue {
    bytes: Vec<u8>,
    position: usize,
    lengths: VecDeque<usize>,
}

impl PacketQueue {
    fn is_empty(&self) -> bool {
        self.lengths.is_empty()
    }

    fn clear(&mut self) {
        self.bytes.clear();
        self.position = 0;
        self.lengths.clear();
    }

    fn pop(&mut self) -> Option<&[u8]> {
        let len = self.lengths.pop_front()?;
        let start = self.position;
        self.position += len;
        self.bytes.get(start..start + len)
    }
}

/// The device end of an emulated USBTMC link around `instrument`.
pub struct EmulatedUsbtmc<D> {
    instrument: D,
    config: EmulatedConfig,
    /// Bulk-OUT bytes not yet parsed into whole transfers.
    from_host: Vec<u8>,
    /// The outstanding REQUEST_DEV_DEP_MSG_IN: bTag and the most bytes the host accepts.
    request: Option<(u8, u32)>,
    /// Reply packets queued on bulk-IN, and the bTag they answer.
    to_host: PacketQueue,
    to_host_tag: Option<u8>,
    /// What the instrument has produced and no reply has carried yet.
    outbox: Vec<u8>,
    outbox_position: usize,
    log: EmulatedLog,
}

impl<D: Read + Write + Send> EmulatedUsbtmc<D> {
    /// A zero maximum packet size is taken as 1, which no real endpoint has but which cannot
    /// divide by zero.
    pub fn new(instrument: D, mut config: EmulatedConfig) -> Self {
        config.max_packet_size = config.max_packet_size.max(1);
        EmulatedUsbtmc {
            instrument,
            config,
            from_host: Vec::new(),
            request: None,
            to_host: PacketQueue::default(),
            to_host_tag: None,
            outbox: Vec::new(),
            outbox_position: 0,
            log: EmulatedLog::default(),
        }
    }

    pub fn instrument(&self) -> &D {
        &self.instrument
    }

    pub fn instrument_mut(&mut self) -> &mut D {
        &mut self.instrument
    }

    pub fn log(&self) -> &EmulatedLog {
        &self.log
    }

    fn stall(what: String) -> io::Error {
        io::Error::new(
            io::ErrorKind::BrokenPipe,
            format!("emulated USBTMC device stalled the endpoint: {what}"),
        )
    }

    /// Parse as many whole bulk-OUT transfers as have arrived.
    fn take_host_transfers(&mut self) -> io::Result<()> {
        while self.from_host.len() >= HEADER_LEN {
            let header = match Header::decode(&self.from_host) {
                Ok(header) => header,
                Err(error) => {
                    self.from_host.clear();
                    return Err(Self::stall(error.to_string()));
                }
            };
            match header.msg_id {
                MsgId::DevDepMsgOut => {
                    if header.transfer_size > MAX_COMMAND_BYTES {
                        self.from_host.clear();
                        return Err(Self::stall(format!(
                            "command of {} bytes is over the {MAX_COMMAND_BYTES}-byte input buffer",
                            header.transfer_size
                        )));
                    }
                    let size = header.transfer_size as usize;
                    let whole = HEADER_LEN + size + padding_len(HEADER_LEN + size);
                    if self.from_host.len() < whole {
                        return Ok(());
                    }
                    self.instrument
                        .write_all(&self.from_host[HEADER_LEN..HEADER_LEN + size])?;
                    self.from_host.drain(..whole);
                    self.log.tags.push(header.tag);
                    self.log.commands += 1;
                    if header.end_of_message() {
                        self.log.commands_with_eom += 1;
                        self.instrument.flush()?;
                    }
                }
                MsgId::DevDepMsgIn => {
                    self.request = Some((header.tag, header.transfer_size));
                    self.from_host.drain(..HEADER_LEN);
                    self.log.tags.push(header.tag);
                }
                MsgId::Trigger => {
                    self.log.triggers += 1;
                    self.from_host.drain(..HEADER_LEN);
                    self.log.tags.push(header.tag);
                }
            }
        }
        Ok(())
    }

    /// Move what the instrument has ready into the device's output buffer: more than `want`
    /// bytes if it has them (so the reply knows whether it ends the message), within a bound.
    fn collect_instrument_output(&mut self, want: usize) -> io::Result<()> {
        // Keep only what no reply has carried yet, at the front.
        self.outbox.drain(..self.outbox_position);
        self.outbox_position = 0;
        let mut chunk = [0u8; 64 * 1024];
        while self.outbox.len() <= want && self.outbox.len() < MAX_OUTPUT_BYTES {
            match self.instrument.read(&mut chunk) {
                Ok(0) => break,
                Ok(n) => self.outbox.extend_from_slice(&chunk[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                    ) =>
                {
                    break;
                }
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    /// Frame what the instrument has produced as the reply to the outstanding request: at
    /// most the requested size, with EOM when nothing more is waiting.
    fn prepare_reply(&mut self) -> io::Result<()> {
        let Some((tag, max_len)) = self.request else {
            return Ok(());
        };
        self.collect_instrument_output(max_len as usize)?;
        let available = self.outbox.len() - self.outbox_position;
        let take = available.min(max_len as usize);
        if take == 0 {
            // Nothing to say yet: the request stays outstanding and bulk-IN NAKs.
            return Ok(());
        }
        let payload = self.outbox_position..self.outbox_position + take;
        self.outbox_position += take;
        let ran_dry = self.outbox_position == self.outbox.len();
        self.request = None;
        let header = Header::dev_dep_msg_in(tag, take as u32, ran_dry).encode();
        let packet = self.config.max_packet_size;
        // The whole reply goes into the queue's buffer in place; only packet lengths are
        // listed, so a megabyte is copied once here.
        let queue = &mut self.to_host;
        queue.clear();
        queue.bytes.extend_from_slice(&header);
        queue.bytes.extend_from_slice(&self.outbox[payload]);
        let framed = queue.bytes.len() + padding_len(queue.bytes.len());
        queue.bytes.resize(framed, 0);
        let mut body_len = framed;
        if self.config.split_header {
            for piece in header.chunks(packet) {
                queue.lengths.push_back(piece.len());
            }
            body_len -= HEADER_LEN;
        }
        if self.config.no_short_packet && body_len % packet != 0 {
            let padded = body_len.div_ceil(packet) * packet;
            queue.bytes.resize(queue.bytes.len() + padded - body_len, 0);
            body_len = padded;
        }
        queue.lengths.extend(
            std::iter::repeat_n(packet, body_len / packet)
                .chain((body_len % packet != 0).then_some(body_len % packet)),
        );
        if !self.config.no_short_packet && body_len % packet == 0 {
            queue.lengths.push_back(0);
        }
        self.to_host_tag = Some(tag);
        Ok(())
    }

    fn forget_bulk_in(&mut self) {
        self.request = None;
        self.to_host.clear();
        self.to_host_tag = None;
    }
}

impl<D: Read + Write + Send> UsbBulk for EmulatedUsbtmc<D> {
    fn bulk_out(&mut self, data: &[u8], _timeout: Duration) -> io::Result<()> {
        self.from_host.extend_from_slice(data);
        self.take_host_transfers()
    }

    fn bulk_in(&mut self, buf: &mut [u8], _timeout: Duration) -> io::Result<usize> {
        let packet = self.config.max_packet_size;
        if buf.is_empty() || buf.len() % packet != 0 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "bulk-IN transfer of {} bytes is not a whole number of {packet}-byte packets",
                    buf.len()
                ),
            ));
        }
        if self.to_host.is_empty() {
            self.prepare_reply()?;
        }
        if self.to_host.is_empty() {
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                "emulated USBTMC device has nothing to send",
            ));
        }
        let mut filled = 0;
        while filled < buf.len() {
            let Some(next) = self.to_host.pop() else {
                // Whole packets ran out before a short one: a real transfer would wait.
                return Err(io::Error::new(
                    io::ErrorKind::TimedOut,
                    "emulated USBTMC device stopped sending mid-transfer",
                ));
            };
            // Packets are never longer than the maximum and `buf` holds whole packets, so this
            // always fits; `min` keeps a mistake from being a panic.
            let n = next.len().min(buf.len() - filled);
            buf[filled..filled + n].copy_from_slice(&next[..n]);
            filled += n;
            if next.len() < packet {
                break;
            }
        }
        if self.to_host.is_empty() {
            self.to_host_tag = None;
        }
        Ok(filled)
    }

    fn control_in(&mut self, request: ControlRequest, _timeout: Duration) -> io::Result<Vec<u8>> {
        self.log.control_requests.push(request.request);
        let success = Status::Success.code();
        let tag = request.value as u8;
        let mut reply = match request.request {
            control::INITIATE_CLEAR => {
                self.from_host.clear();
                self.forget_bulk_in();
                self.outbox.clear();
                self.outbox_position = 0;
                vec![success]
            }
            control::CHECK_CLEAR_STATUS => vec![success, 0],
            control::INITIATE_ABORT_BULK_IN => {
                let in_flight = self
                    .to_host_tag
                    .or(self.request.map(|(request_tag, _)| request_tag));
                match in_flight {
                    Some(current) if current == tag => {
                        self.forget_bulk_in();
                        vec![success, tag]
                    }
                    Some(current) => vec![Status::TransferNotInProgress.code(), current],
                    None => vec![Status::Failed.code(), 0],
                }
            }
            control::INITIATE_ABORT_BULK_OUT => {
                if self.from_host.is_empty() {
                    vec![Status::Failed.code(), 0]
                } else {
                    self.from_host.clear();
                    vec![success, tag]
                }
            }
            control::CHECK_ABORT_BULK_IN_STATUS | control::CHECK_ABORT_BULK_OUT_STATUS => {
                vec![success, 0, 0, 0, 0, 0, 0, 0]
            }
            control::GET_CAPABILITIES => self.config.capabilities.encode().to_vec(),
            control::READ_STATUS_BYTE => {
                // MAV (bit 4) while a reply waits on bulk-IN.
                let mav = if self.to_host.is_empty() { 0 } else { 0x10 };
                vec![success, tag, mav]
            }
            other => return Err(Self::stall(format!("unsupported control request {other}"))),
        };
        reply.truncate(request.length.into());
        Ok(reply)
    }

    fn clear_halt(&mut self, _endpoint: u8) -> io::Result<()> {
        self.log.clear_halts += 1;
        Ok(())
    }

    fn max_packet_size(&self) -> usize {
        self.config.max_packet_size
    }

    fn endpoints(&self) -> Endpoints {
        Endpoints {
            interface: 0,
            bulk_in: 0x82,
            bulk_out: 0x01,
        }
    }
}
