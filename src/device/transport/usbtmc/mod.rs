//! USBTMC: SCPI over USB bulk endpoints with the 12-byte USBTMC framing, generic over a small
//! [`UsbBulk`] backend so the same host code runs against a real device ([`nusb_backend`]) and
//! against an emulated device in memory (`test_support::emulated_usbtmc`) in tests.
//!
//! Writing: bytes are buffered and sent as one DEV_DEP_MSG_OUT with EOM when they end in a
//! newline (the SCPI message terminator), on `flush`, or before a read; so `write!` with several
//! pieces still makes one message. Larger buffers go out in `max_transfer_size` pieces without
//! EOM.
//!
//! Reading: each read that finds no buffered reply sends a REQUEST_DEV_DEP_MSG_IN with a fresh
//! bTag and reads the reply: first one packet (it holds the header, and a single packet always
//! completes, even from a device that never sends a short packet), then exactly the rest
//! TransferSize announced, rounded up to whole packets. A short packet after the header ends
//! the transfer; a header alone in its own packet (a split header) does not. Every transfer
//! has the timeout; on a timeout the host aborts the bulk-IN transfer and clears the device,
//! then reports `TimedOut`. A reply with a wrong bTag, MsgID or length is an `InvalidData`
//! error carrying a [`UsbtmcError`]; the device is cleared before it is returned so the next
//! query starts clean. The device is also cleared at open.

pub mod control;
pub mod header;
pub mod nusb_backend;
#[cfg(feature = "libusb")]
pub mod rusb_backend;
#[cfg(test)]
mod tests;

use super::Transport;
use control::{Capabilities, ControlError, ControlRequest, Status};
use header::{HEADER_LEN, Header, HeaderError, TagSequence};
use std::io::{self, Read, Write};
use std::time::Duration;

/// Reply bytes asked for per REQUEST_DEV_DEP_MSG_IN unless changed: large enough that a
/// waveform moves in few transfers, small enough to allocate without thought.
pub const DEFAULT_MAX_TRANSFER_SIZE: u32 = 1 << 20;

/// How many times the host polls CHECK_*_STATUS while the device says PENDING.
const STATUS_POLLS: usize = 50;
/// Empty bulk-IN transfers tolerated before the header (stray zero-length packets).
const EMPTY_TRANSFERS_TOLERATED: usize = 8;

/// The endpoints and interface a USBTMC backend talks to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Endpoints {
    pub interface: u8,
    /// Bulk-IN endpoint address (with the 0x80 bit).
    pub bulk_in: u8,
    pub bulk_out: u8,
}

/// The USB operations USBTMC needs, and nothing more.
pub trait UsbBulk: Send {
    /// Send one whole bulk-OUT transfer.
    fn bulk_out(&mut self, data: &[u8], timeout: Duration) -> io::Result<()>;

    /// Receive one bulk-IN transfer into `buf`, whose length is a non-zero multiple of
    /// [`UsbBulk::max_packet_size`]: it completes when `buf` is full or a packet shorter than
    /// the maximum (possibly empty) arrives. Returns the bytes received; `TimedOut` when
    /// nothing completes within `timeout`.
    fn bulk_in(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;

    /// A class control-IN request on endpoint 0; returns the bytes of the reply.
    fn control_in(&mut self, request: ControlRequest, timeout: Duration) -> io::Result<Vec<u8>>;

    /// CLEAR_FEATURE(ENDPOINT_HALT) on `endpoint`, resetting its data toggle.
    fn clear_halt(&mut self, endpoint: u8) -> io::Result<()>;

    /// wMaxPacketSize of the bulk-IN endpoint.
    fn max_packet_size(&self) -> usize;

    fn endpoints(&self) -> Endpoints;
}

impl<B: UsbBulk + ?Sized> UsbBulk for Box<B> {
    fn bulk_out(&mut self, data: &[u8], timeout: Duration) -> io::Result<()> {
        (**self).bulk_out(data, timeout)
    }
    fn bulk_in(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        (**self).bulk_in(buf, timeout)
    }
    fn control_in(&mut self, request: ControlRequest, timeout: Duration) -> io::Result<Vec<u8>> {
        (**self).control_in(request, timeout)
    }
    fn clear_halt(&mut self, endpoint: u8) -> io::Result<()> {
        (**self).clear_halt(endpoint)
    }
    fn max_packet_size(&self) -> usize {
        (**self).max_packet_size()
    }
    fn endpoints(&self) -> Endpoints {
        (**self).endpoints()
    }
}

/// A USBTMC protocol failure: what the device sent that the host cannot accept.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UsbtmcError {
    #[error(transparent)]
    Header(#[from] HeaderError),
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error("USBTMC {request} answered {status}")]
    ControlStatus {
        request: &'static str,
        status: Status,
    },
    #[error("USBTMC {request} still pending after {polls} status checks")]
    StillPending { request: &'static str, polls: usize },
    #[error(
        "USBTMC reply announced {announced} bytes but the transfer ended after {received} (a short packet came early)"
    )]
    ShortReply { announced: u32, received: usize },
    #[error("USBTMC reply announced {announced} bytes but {extra} more non-padding bytes followed")]
    ExtraData { announced: u32, extra: usize },
    #[error("USBTMC device sent {0} empty transfers in a row instead of a reply header")]
    EmptyTransfers(usize),
    #[error("the USB backend reports a max packet size of 0")]
    ZeroPacketSize,
}

impl UsbtmcError {
    fn into_io(self, name: &str, after: &str) -> io::Error {
        io::Error::new(
            io::ErrorKind::InvalidData,
            DeviceError {
                device: name.to_string(),
                after: after.to_string(),
                error: self,
            },
        )
    }
}

/// A [`UsbtmcError`] with the device it came from and what the host did about it; the
/// payload of the `InvalidData` I/O errors this transport returns (downcast to inspect).
#[derive(Debug, thiserror::Error)]
#[error("{device}: {error}{after}")]
pub struct DeviceError {
    pub device: String,
    after: String,
    #[source]
    pub error: UsbtmcError,
}

/// A USBTMC instrument over any [`UsbBulk`] backend.
pub struct UsbtmcTransport<B: UsbBulk> {
    bulk: B,
    name: String,
    timeout: Duration,
    tags: TagSequence,
    status_tags: control::StatusTagSequence,
    max_transfer_size: u32,
    capabilities: Option<Capabilities>,
    pending_out: Vec<u8>,
    reply: Vec<u8>,
    reply_position: usize,
    reply_ended_message: bool,
}

impl<B: UsbBulk> UsbtmcTransport<B> {
    /// Take over `bulk`: clear the device (INITIATE_CLEAR, then the bulk-OUT halt) so no
    /// half-finished exchange of an earlier program leaks into ours, and read its
    /// capabilities (a device that refuses GET_CAPABILITIES is still usable).
    pub fn open(bulk: B, name: impl Into<String>, timeout: Duration) -> io::Result<Self> {
        if bulk.max_packet_size() == 0 {
            return Err(UsbtmcError::ZeroPacketSize.into_io(&name.into(), ""));
        }
        let mut transport = UsbtmcTransport {
            bulk,
            name: name.into(),
            timeout,
            tags: TagSequence::new(),
            status_tags: Default::default(),
            max_transfer_size: DEFAULT_MAX_TRANSFER_SIZE,
            capabilities: None,
            pending_out: Vec::new(),
            reply: Vec::new(),
            reply_position: 0,
            reply_ended_message: true,
        };
        transport.device_clear()?;
        transport.capabilities = transport.read_capabilities().ok();
        Ok(transport)
    }

    /// What GET_CAPABILITIES said at open, if the device answered it.
    pub fn capabilities(&self) -> Option<&Capabilities> {
        self.capabilities.as_ref()
    }

    /// Change how many reply bytes one REQUEST_DEV_DEP_MSG_IN asks for (at least one packet).
    pub fn set_max_transfer_size(&mut self, bytes: u32) {
        self.max_transfer_size = bytes.max(self.bulk.max_packet_size() as u32).max(1);
    }

    /// The backend, for tests that inspect the emulated device.
    pub fn backend(&self) -> &B {
        &self.bulk
    }

    pub fn backend_mut(&mut self) -> &mut B {
        &mut self.bulk
    }

    /// Whether the last reply transfer read carried EOM (the device's message is complete).
    pub fn reply_ended_message(&self) -> bool {
        self.reply_ended_message && self.reply_position == self.reply.len()
    }

    /// Read one whole device message: transfers until one carries EOM, at most `limit_bytes`.
    pub fn read_message(&mut self, limit_bytes: usize) -> io::Result<Vec<u8>> {
        let mut message = Vec::new();
        let mut chunk = vec![0u8; 64 * 1024];
        loop {
            let n = self.read(&mut chunk)?;
            message.extend_from_slice(&chunk[..n]);
            if self.reply_ended_message() {
                return Ok(message);
            }
            if message.len() > limit_bytes {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!(
                        "{}: device message longer than the {limit_bytes}-byte limit",
                        self.name
                    ),
                ));
            }
        }
    }

    /// Send a USB488 TRIGGER bulk message (the device must list `trigger` in its capabilities).
    pub fn trigger(&mut self) -> io::Result<()> {
        self.send_pending(true)?;
        let tag = self.tags.next_tag();
        let frame = header::frame_out(&Header::trigger(tag), &[]);
        self.send_frame(&frame, tag)
    }

    /// USB488 READ_STATUS_BYTE: the IEEE 488.2 status byte through the control endpoint.
    pub fn read_status_byte(&mut self) -> io::Result<u8> {
        let tag = self.status_tags.next_tag();
        let interface = self.bulk.endpoints().interface;
        let bytes = self.control(ControlRequest::read_status_byte(tag, interface))?;
        let reply = control::decode_status_byte(&bytes).map_err(|e| self.protocol(e.into(), ""))?;
        if reply.status != Status::Success {
            return Err(self.protocol(
                UsbtmcError::ControlStatus {
                    request: "READ_STATUS_BYTE",
                    status: reply.status,
                },
                "",
            ));
        }
        Ok(reply.status_byte)
    }

    fn read_capabilities(&mut self) -> io::Result<Capabilities> {
        let interface = self.bulk.endpoints().interface;
        let bytes = self.control(ControlRequest::get_capabilities(interface))?;
        let capabilities =
            control::decode_capabilities(&bytes).map_err(|e| self.protocol(e.into(), ""))?;
        if capabilities.status() != Status::Success {
            return Err(self.protocol(
                UsbtmcError::ControlStatus {
                    request: "GET_CAPABILITIES",
                    status: capabilities.status(),
                },
                "",
            ));
        }
        Ok(capabilities)
    }

    fn control(&mut self, request: ControlRequest) -> io::Result<Vec<u8>> {
        self.bulk
            .control_in(request, self.timeout)
            .map_err(|e| self.io_context(e, "control request"))
    }

    fn protocol(&self, error: UsbtmcError, after: &str) -> io::Error {
        error.into_io(&self.name, after)
    }

    fn io_context(&self, error: io::Error, doing: &str) -> io::Error {
        let kind = error.kind();
        let message = if kind == io::ErrorKind::TimedOut {
            format!(
                "{}: {doing} timed out after {} s",
                self.name,
                self.timeout.as_secs_f64()
            )
        } else {
            format!("{}: {doing} failed: {error}", self.name)
        };
        io::Error::new(kind, message)
    }

    /// Send what `write` has buffered as DEV_DEP_MSG_OUT transfers, the last with EOM when
    /// `end_of_message`.
    fn send_pending(&mut self, end_of_message: bool) -> io::Result<()> {
        let chunk_limit = self.max_transfer_size as usize;
        while !self.pending_out.is_empty() {
            let take = self.pending_out.len().min(chunk_limit);
            let last = take == self.pending_out.len();
            if last && !end_of_message {
                return Ok(());
            }
            let payload: Vec<u8> = self.pending_out.drain(..take).collect();
            let tag = self.tags.next_tag();
            let frame = header::frame_out(
                &Header::dev_dep_msg_out(tag, payload.len() as u32, last && end_of_message),
                &payload,
            );
            self.send_frame(&frame, tag)?;
        }
        Ok(())
    }

    fn send_frame(&mut self, frame: &[u8], tag: u8) -> io::Result<()> {
        match self.bulk.bulk_out(frame, self.timeout) {
            Ok(()) => Ok(()),
            Err(error) if error.kind() == io::ErrorKind::TimedOut => {
                let recovery = self.abort_bulk_out(tag);
                Err(self.timed_out("write", recovery))
            }
            Err(error) => Err(self.io_context(error, "bulk-OUT transfer")),
        }
    }

    fn timed_out(&self, doing: &str, recovery: io::Result<()>) -> io::Error {
        let after = match recovery {
            Ok(()) => "the transfer was aborted and the device cleared".to_string(),
            Err(e) => format!("aborting the transfer failed too: {e}"),
        };
        io::Error::new(
            io::ErrorKind::TimedOut,
            format!(
                "{}: {doing} timed out after {} s ({after})",
                self.name,
                self.timeout.as_secs_f64()
            ),
        )
    }

    /// Fetch the next reply transfer into `self.reply`.
    fn fetch_reply(&mut self) -> io::Result<()> {
        self.send_pending(true)?;
        let tag = self.tags.next_tag();
        let requested = self.max_transfer_size;
        let request = header::frame_out(&Header::request_dev_dep_msg_in(tag, requested, None), &[]);
        self.send_frame(&request, tag)?;
        match self.receive_reply(tag, requested) {
            Ok(()) => Ok(()),
            Err(Receive::Io(error)) if error.kind() == io::ErrorKind::TimedOut => {
                let recovery = self.abort_bulk_in(tag).and_then(|()| self.device_clear());
                Err(self.timed_out("read", recovery))
            }
            Err(Receive::Io(error)) => Err(self.io_context(error, "bulk-IN transfer")),
            Err(Receive::Protocol(error)) => {
                let after = match self.abort_bulk_in(tag).and_then(|()| self.device_clear()) {
                    Ok(()) => "; the device was cleared".to_string(),
                    Err(e) => format!("; clearing the device failed too: {e}"),
                };
                Err(self.protocol(error, &after))
            }
        }
    }

    fn receive_reply(&mut self, tag: u8, requested: u32) -> Result<(), Receive> {
        let packet = self.bulk.max_packet_size();
        // The reply buffer is reused from transfer to transfer (fresh megabytes cost page
        // faults); it holds the header too, and reading starts after it.
        let mut buffer = std::mem::take(&mut self.reply);
        buffer.clear();
        self.reply_position = 0;
        let mut empty = 0;
        let mut last_was_short = false;
        // The header: one packet at a time until 12 bytes are here.
        while buffer.len() < HEADER_LEN {
            let start = buffer.len();
            buffer.resize(start + packet, 0);
            let n = self.bulk.bulk_in(&mut buffer[start..], self.timeout)?;
            buffer.truncate(start + n);
            last_was_short = n < packet;
            if n == 0 {
                empty += 1;
                if empty > EMPTY_TRANSFERS_TOLERATED {
                    return Err(UsbtmcError::EmptyTransfers(empty).into());
                }
            }
        }
        let header = Header::decode_reply(&buffer, tag, requested)?;
        let announced = header.transfer_size as usize;
        let end = HEADER_LEN + announced;
        // A short packet that carried payload ended the transfer; a header alone in a short
        // packet (the split-header quirk) did not.
        let mut ended = last_was_short && buffer.len() > HEADER_LEN;
        // The rest, in exactly as many whole packets as it needs.
        while buffer.len() < end {
            if ended {
                return Err(UsbtmcError::ShortReply {
                    announced: header.transfer_size,
                    received: buffer.len() - HEADER_LEN,
                }
                .into());
            }
            let ask = (end - buffer.len()).div_ceil(packet) * packet;
            let start = buffer.len();
            buffer.resize(start + ask, 0);
            let n = self.bulk.bulk_in(&mut buffer[start..], self.timeout)?;
            buffer.truncate(start + n);
            // Fewer bytes than asked means the transfer ended on a short packet.
            ended = n < ask;
        }
        // Bytes past TransferSize are alignment padding (up to a packet's worth from devices
        // that never send a short packet); anything but zeros there is a length lie.
        if buffer[end..].iter().any(|&b| b != 0) {
            return Err(UsbtmcError::ExtraData {
                announced: header.transfer_size,
                extra: buffer.len() - end,
            }
            .into());
        }
        buffer.truncate(end);
        self.reply = buffer;
        self.reply_position = HEADER_LEN;
        self.reply_ended_message = header.end_of_message();
        Ok(())
    }

    /// INITIATE_ABORT_BULK_IN for `tag`, drain what the device still sends, wait for
    /// CHECK_ABORT_BULK_IN_STATUS to leave PENDING.
    fn abort_bulk_in(&mut self, tag: u8) -> io::Result<()> {
        let endpoint = self.bulk.endpoints().bulk_in;
        let bytes = self.control(ControlRequest::initiate_abort_bulk_in(tag, endpoint))?;
        let reply =
            control::decode_initiate_abort(&bytes).map_err(|e| self.protocol(e.into(), ""))?;
        if reply.status != Status::Success {
            // FAILED / TRANSFER_NOT_IN_PROGRESS: nothing of that tag is queued; the clear that
            // follows resets the rest.
            return Ok(());
        }
        self.drain_bulk_in();
        for _ in 0..STATUS_POLLS {
            let bytes = self.control(ControlRequest::check_abort_bulk_in_status(endpoint))?;
            let check =
                control::decode_check_abort(&bytes).map_err(|e| self.protocol(e.into(), ""))?;
            match check.status {
                Status::Pending => {
                    if check.bulk_in_has_data {
                        self.drain_bulk_in();
                    } else {
                        std::thread::sleep(Duration::from_millis(1));
                    }
                }
                _ => return Ok(()),
            }
        }
        Err(self.protocol(
            UsbtmcError::StillPending {
                request: "ABORT_BULK_IN",
                polls: STATUS_POLLS,
            },
            "",
        ))
    }

    fn abort_bulk_out(&mut self, tag: u8) -> io::Result<()> {
        let endpoint = self.bulk.endpoints().bulk_out;
        let bytes = self.control(ControlRequest::initiate_abort_bulk_out(tag, endpoint))?;
        let reply =
            control::decode_initiate_abort(&bytes).map_err(|e| self.protocol(e.into(), ""))?;
        if reply.status == Status::Success {
            let mut finished = false;
            for _ in 0..STATUS_POLLS {
                let bytes = self.control(ControlRequest::check_abort_bulk_out_status(endpoint))?;
                let check =
                    control::decode_check_abort(&bytes).map_err(|e| self.protocol(e.into(), ""))?;
                if check.status != Status::Pending {
                    finished = true;
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            if !finished {
                return Err(self.protocol(
                    UsbtmcError::StillPending {
                        request: "ABORT_BULK_OUT",
                        polls: STATUS_POLLS,
                    },
                    "",
                ));
            }
        }
        self.bulk
            .clear_halt(endpoint)
            .map_err(|e| self.io_context(e, "clearing the bulk-OUT halt"))
    }

    /// Read and discard bulk-IN until a short packet or nothing comes, within a bounded number
    /// of transfers (a device that keeps talking cannot hold the host).
    fn drain_bulk_in(&mut self) {
        let packet = self.bulk.max_packet_size();
        let mut scratch = vec![0u8; packet * 64];
        for _ in 0..64 {
            match self.bulk.bulk_in(&mut scratch, Duration::from_millis(20)) {
                Ok(n) if n == scratch.len() => continue,
                _ => return,
            }
        }
    }

    /// INITIATE_CLEAR, wait for CHECK_CLEAR_STATUS, clear the bulk-OUT halt; forget any
    /// buffered bytes in both directions.
    fn device_clear(&mut self) -> io::Result<()> {
        self.pending_out.clear();
        self.reply.clear();
        self.reply_position = 0;
        self.reply_ended_message = true;
        let endpoints = self.bulk.endpoints();
        let bytes = self.control(ControlRequest::initiate_clear(endpoints.interface))?;
        let status =
            control::decode_initiate_clear(&bytes).map_err(|e| self.protocol(e.into(), ""))?;
        if status != Status::Success {
            return Err(self.protocol(
                UsbtmcError::ControlStatus {
                    request: "INITIATE_CLEAR",
                    status,
                },
                "",
            ));
        }
        let mut finished = false;
        for _ in 0..STATUS_POLLS {
            let bytes = self.control(ControlRequest::check_clear_status(endpoints.interface))?;
            let check =
                control::decode_check_clear(&bytes).map_err(|e| self.protocol(e.into(), ""))?;
            if check.status != Status::Pending {
                finished = true;
                break;
            }
            if check.bulk_in_has_data {
                self.drain_bulk_in();
            } else {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        if !finished {
            return Err(self.protocol(
                UsbtmcError::StillPending {
                    request: "CLEAR",
                    polls: STATUS_POLLS,
                },
                "",
            ));
        }
        self.bulk
            .clear_halt(endpoints.bulk_out)
            .map_err(|e| self.io_context(e, "clearing the bulk-OUT halt"))
    }
}

/// The two ways receiving a reply fails: the pipe, or what came through it.
enum Receive {
    Io(io::Error),
    Protocol(UsbtmcError),
}

impl From<io::Error> for Receive {
    fn from(error: io::Error) -> Self {
        Receive::Io(error)
    }
}

impl From<UsbtmcError> for Receive {
    fn from(error: UsbtmcError) -> Self {
        Receive::Protocol(error)
    }
}

impl From<HeaderError> for Receive {
    fn from(error: HeaderError) -> Self {
        Receive::Protocol(error.into())
    }
}

impl<B: UsbBulk> Read for UsbtmcTransport<B> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        // A device may answer a request with an empty transfer when it has nothing yet; ask
        // again (bounded) rather than return a zero-length read that means end of file.
        let mut empty_replies = 0;
        while self.reply_position == self.reply.len() {
            self.fetch_reply()?;
            if self.reply_position == self.reply.len() {
                empty_replies += 1;
                if empty_replies > EMPTY_TRANSFERS_TOLERATED {
                    return Err(io::Error::new(
                        io::ErrorKind::TimedOut,
                        format!(
                            "{}: the device answered {empty_replies} requests with empty transfers",
                            self.name
                        ),
                    ));
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        let n = buf.len().min(self.reply.len() - self.reply_position);
        buf[..n].copy_from_slice(&self.reply[self.reply_position..self.reply_position + n]);
        self.reply_position += n;
        Ok(n)
    }
}

impl<B: UsbBulk> Write for UsbtmcTransport<B> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.pending_out.extend_from_slice(buf);
        let ends_message = self.pending_out.last() == Some(&b'\n');
        self.send_pending(ends_message)?;
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        self.send_pending(true)
    }
}

impl<B: UsbBulk> Transport for UsbtmcTransport<B> {
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        if timeout.is_zero() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the timeout must be longer than zero",
            ));
        }
        self.timeout = timeout;
        Ok(())
    }

    fn timeout(&self) -> Duration {
        self.timeout
    }

    fn clear(&mut self) -> io::Result<()> {
        self.device_clear()
    }

    fn describe(&self) -> String {
        self.name.clone()
    }
}
