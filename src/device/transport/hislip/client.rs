//! The HiSLIP host side (IVI-6.1, version 1.0, synchronous mode): open the synchronous channel
//! (Initialize, InitializeResponse with the session id), then the asynchronous one
//! (AsyncInitialize with that id), agree on the largest message (AsyncMaximumMessageSize), and
//! move SCPI as Data / DataEND messages with message ids.
//!
//! Writing is buffered and sent as one DataEND when the bytes end in a newline or on `flush`
//! (Data pieces first when longer than the server takes). Each message carries the next message
//! id (from 0xFFFFFF00, adding 2) and, in its control code, whether the reply to the previous
//! one was read to its end (RMT delivered). Reads take the Data and DataEND messages whose id is
//! that of the last message sent (or 0xFFFFFFFF) and skip others: the late answer to a query
//! given up on never passes for the next one's. An Error is an `InvalidData` error naming its
//! code; a FatalError ends the connection. `clear` is the device clear: AsyncDeviceClear on the
//! asynchronous channel, then DeviceClearComplete on the synchronous one, whose
//! DeviceClearAcknowledge comes after every stale reply; the message ids start again.
//! [`HislipTransport::lock`], [`HislipTransport::lock_shared`] and [`HislipTransport::unlock`]
//! take and release the exclusive lock or a shared one named by its lock string (AsyncLock),
//! and [`HislipTransport::lock_info`] asks who holds what (AsyncLockInfo).

use super::message::{
    ANY_MESSAGE_ID, FIRST_MESSAGE_ID, HISLIP_PORT, Header, MessageType, PROTOCOL_VERSION_1_0,
    VENDOR_ID, describe, lock,
};
use super::message_io::{MessageReader, write_message};
use crate::device::transport::Transport;
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// The longest lock string sent (VISA's key buffers are 256 bytes; IVI-6.1 gives no limit the
/// references searched show, so this side's bound).
pub const MAX_LOCK_STRING: usize = 256;

/// Which lock a release let go of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Released {
    Exclusive,
    Shared,
}

/// What AsyncLockInfo says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LockInfo {
    pub exclusive_held: bool,
    /// Sessions holding the exclusive lock or a shared one.
    pub holders: u32,
}

/// The largest message this side accepts, told to the server: 1 MiB as the VISA default.
pub const CLIENT_MAX_MESSAGE: u64 = 1 << 20;
/// Error and FatalError texts and other control messages are short; this bounds them.
const MAX_CONTROL_PAYLOAD: u64 = 4096;

/// Why a HiSLIP session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum HislipOpenError {
    #[error("{resource}: cannot resolve the host `{host}`: {source}")]
    Resolve {
        resource: String,
        host: String,
        #[source]
        source: io::Error,
    },
    #[error(
        "{resource}: cannot connect to {address} ({source}; HiSLIP servers listen on port {HISLIP_PORT}, is HiSLIP enabled on the instrument?)"
    )]
    Connect {
        resource: String,
        address: SocketAddr,
        #[source]
        source: io::Error,
    },
    #[error("{resource}: the HiSLIP {step} failed: {source}")]
    Handshake {
        resource: String,
        step: &'static str,
        #[source]
        source: io::Error,
    },
    #[error("the timeout must be longer than zero")]
    ZeroTimeout,
}

/// A HiSLIP session with one instrument.
pub struct HislipTransport {
    sync: TcpStream,
    sync_reader: MessageReader,
    asynchronous: TcpStream,
    async_reader: MessageReader,
    session_id: u16,
    server_version: u16,
    /// The largest message the server takes (what it answered to AsyncMaximumMessageSize).
    server_max_message: u64,
    next_message_id: u32,
    /// The id of the last Data, DataEND or Trigger sent: replies must carry it.
    last_message_id: Option<u32>,
    /// The reply to the last message was read to its DataEND.
    rmt_delivered: bool,
    outgoing: Vec<u8>,
    reply: Vec<u8>,
    reply_at: usize,
    /// The buffered reply came in a DataEND: once handed out, RMT is delivered.
    reply_is_end: bool,
    timeout: Duration,
    fatal: Option<String>,
    name: String,
}

fn connect(address: SocketAddr, timeout: Duration) -> io::Result<TcpStream> {
    let stream = TcpStream::connect_timeout(&address, timeout)?;
    stream.set_nodelay(true)?;
    stream.set_read_timeout(Some(timeout))?;
    stream.set_write_timeout(Some(timeout))?;
    Ok(stream)
}

/// Read messages from `stream` until one of `wanted` kinds arrives; an Error or FatalError in
/// between is returned as an error.
fn expect(
    stream: &mut TcpStream,
    reader: &mut MessageReader,
    wanted: &[MessageType],
    deadline: Instant,
) -> io::Result<(Header, Vec<u8>)> {
    loop {
        if Instant::now() > deadline {
            return Err(io::Error::new(io::ErrorKind::TimedOut, "no answer in time"));
        }
        let Some((header, payload)) = reader.poll(stream, MAX_CONTROL_PAYLOAD)? else {
            continue;
        };
        if wanted.contains(&header.kind) {
            return Ok((header, payload));
        }
        match header.kind {
            MessageType::FatalError | MessageType::Error => {
                return Err(io::Error::other(format!(
                    "the server sent {:?} {} ({}): {}",
                    header.kind,
                    header.control,
                    describe(header.kind, header.control),
                    String::from_utf8_lossy(&payload)
                )));
            }
            // Unsolicited service requests are no answer; anything else out of turn neither.
            _ => continue,
        }
    }
}

impl HislipTransport {
    /// Open a session with `sub_address` (`hislip0`) at `host:port`.
    pub fn open(
        resource: &str,
        host: &str,
        port: u16,
        sub_address: &str,
        timeout: Duration,
    ) -> Result<Self, HislipOpenError> {
        if timeout.is_zero() {
            return Err(HislipOpenError::ZeroTimeout);
        }
        let addresses: Vec<SocketAddr> = (host, port)
            .to_socket_addrs()
            .map_err(|source| HislipOpenError::Resolve {
                resource: resource.to_string(),
                host: host.to_string(),
                source,
            })?
            .collect();
        let mut last = None;
        for address in addresses {
            match connect(address, timeout) {
                Ok(sync) => return Self::handshake(resource, address, sync, sub_address, timeout),
                Err(source) => {
                    last = Some(HislipOpenError::Connect {
                        resource: resource.to_string(),
                        address,
                        source,
                    })
                }
            }
        }
        Err(last.unwrap_or_else(|| HislipOpenError::Resolve {
            resource: resource.to_string(),
            host: host.to_string(),
            source: io::Error::new(io::ErrorKind::NotFound, "no address"),
        }))
    }

    fn handshake(
        resource: &str,
        address: SocketAddr,
        mut sync: TcpStream,
        sub_address: &str,
        timeout: Duration,
    ) -> Result<Self, HislipOpenError> {
        let failed = |step: &'static str| {
            move |source: io::Error| HislipOpenError::Handshake {
                resource: resource.to_string(),
                step,
                source,
            }
        };
        let deadline = Instant::now() + timeout;
        let mut sync_reader = MessageReader::new();
        let parameter =
            (u32::from(PROTOCOL_VERSION_1_0) << 16) | u32::from(u16::from_be_bytes(VENDOR_ID));
        write_message(
            &mut sync,
            MessageType::Initialize,
            0,
            parameter,
            sub_address.as_bytes(),
        )
        .map_err(failed("Initialize"))?;
        let (response, _) = expect(
            &mut sync,
            &mut sync_reader,
            &[MessageType::InitializeResponse],
            deadline,
        )
        .map_err(failed("Initialize"))?;
        let (server_version, session_id) = response.parameter_halves();
        let mut asynchronous =
            connect(address, timeout).map_err(failed("asynchronous channel's connect"))?;
        let mut async_reader = MessageReader::new();
        write_message(
            &mut asynchronous,
            MessageType::AsyncInitialize,
            0,
            u32::from(session_id),
            &[],
        )
        .map_err(failed("AsyncInitialize"))?;
        expect(
            &mut asynchronous,
            &mut async_reader,
            &[MessageType::AsyncInitializeResponse],
            deadline,
        )
        .map_err(failed("AsyncInitialize"))?;
        write_message(
            &mut asynchronous,
            MessageType::AsyncMaximumMessageSize,
            0,
            0,
            &CLIENT_MAX_MESSAGE.to_be_bytes(),
        )
        .map_err(failed("AsyncMaximumMessageSize"))?;
        let (_, size) = expect(
            &mut asynchronous,
            &mut async_reader,
            &[MessageType::AsyncMaximumMessageSizeResponse],
            deadline,
        )
        .map_err(failed("AsyncMaximumMessageSize"))?;
        let server_max_message = match <[u8; 8]>::try_from(size.as_slice()) {
            Ok(bytes) => u64::from_be_bytes(bytes),
            Err(_) => {
                return Err(failed("AsyncMaximumMessageSize")(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("the response carries {} bytes, not 8", size.len()),
                )));
            }
        };
        Ok(HislipTransport {
            sync,
            sync_reader,
            asynchronous,
            async_reader,
            session_id,
            server_version,
            server_max_message,
            next_message_id: FIRST_MESSAGE_ID,
            last_message_id: None,
            rmt_delivered: false,
            outgoing: Vec::new(),
            reply: Vec::new(),
            reply_at: 0,
            reply_is_end: false,
            timeout,
            fatal: None,
            name: resource.to_string(),
        })
    }

    pub fn renamed(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    pub fn session_id(&self) -> u16 {
        self.session_id
    }

    /// The server's protocol version, (major << 8) | minor.
    pub fn server_version(&self) -> u16 {
        self.server_version
    }

    pub fn server_max_message(&self) -> u64 {
        self.server_max_message
    }

    fn context(&self, e: io::Error, doing: &str) -> io::Error {
        let kind = match e.kind() {
            io::ErrorKind::WouldBlock => io::ErrorKind::TimedOut,
            kind => kind,
        };
        io::Error::new(kind, format!("{}: {doing}: {e}", self.name))
    }

    fn check_alive(&self) -> io::Result<()> {
        match &self.fatal {
            Some(why) => Err(io::Error::new(
                io::ErrorKind::NotConnected,
                format!("{}: the session ended: {why}", self.name),
            )),
            None => Ok(()),
        }
    }

    fn send_outgoing(&mut self, end: bool) -> io::Result<()> {
        self.check_alive()?;
        let data = std::mem::take(&mut self.outgoing);
        // The server's limit counts the header too.
        let piece = (self.server_max_message.saturating_sub(16)).clamp(1, 1 << 24) as usize;
        let chunks: Vec<&[u8]> = if data.is_empty() {
            vec![&[][..]]
        } else {
            data.chunks(piece).collect()
        };
        let count = chunks.len();
        for (i, chunk) in chunks.into_iter().enumerate() {
            let kind = if i + 1 == count && end {
                MessageType::DataEnd
            } else {
                MessageType::Data
            };
            let id = self.next_message_id;
            let rmt = u8::from(std::mem::take(&mut self.rmt_delivered));
            write_message(&mut self.sync, kind, rmt, id, chunk)
                .map_err(|e| self.context(e, "sending Data"))?;
            self.last_message_id = Some(id);
            self.next_message_id = id.wrapping_add(2);
        }
        // A new message makes any unread rest of the old reply stale.
        self.reply.clear();
        self.reply_at = 0;
        Ok(())
    }

    /// Read the next Data or DataEND for the last message sent into the reply buffer.
    fn fetch(&mut self) -> io::Result<()> {
        self.check_alive()?;
        let max_payload = CLIENT_MAX_MESSAGE.max(self.server_max_message);
        loop {
            let polled = self.sync_reader.poll(&mut self.sync, max_payload);
            let (header, payload) = match polled {
                Ok(Some(message)) => message,
                Ok(None) => continue,
                Err(e) => {
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) {
                        return Err(io::Error::new(
                            io::ErrorKind::TimedOut,
                            format!(
                                "{}: no reply within {} s",
                                self.name,
                                self.timeout.as_secs_f64()
                            ),
                        ));
                    }
                    if e.kind() != io::ErrorKind::InvalidData {
                        self.fatal = Some(e.to_string());
                    }
                    return Err(self.context(e, "reading a reply"));
                }
            };
            match header.kind {
                MessageType::Data | MessageType::DataEnd => {
                    let ours = header.parameter == ANY_MESSAGE_ID
                        || Some(header.parameter) == self.last_message_id;
                    if !ours || payload.is_empty() && header.kind == MessageType::Data {
                        continue;
                    }
                    self.reply_is_end = header.kind == MessageType::DataEnd;
                    if payload.is_empty() {
                        // An empty DataEND ends the message with nothing to hand out.
                        self.rmt_delivered = true;
                        continue;
                    }
                    self.reply = payload;
                    self.reply_at = 0;
                    return Ok(());
                }
                MessageType::Error => {
                    return Err(io::Error::new(
                        io::ErrorKind::InvalidData,
                        format!(
                            "{}: the instrument sent HiSLIP Error {} ({}): {}",
                            self.name,
                            header.control,
                            describe(header.kind, header.control),
                            String::from_utf8_lossy(&payload)
                        ),
                    ));
                }
                MessageType::FatalError => {
                    let why = format!(
                        "HiSLIP FatalError {} ({}): {}",
                        header.control,
                        describe(header.kind, header.control),
                        String::from_utf8_lossy(&payload)
                    );
                    self.fatal = Some(why.clone());
                    return Err(io::Error::new(
                        io::ErrorKind::ConnectionAborted,
                        format!("{}: the instrument sent {why}", self.name),
                    ));
                }
                // Interrupted and anything else on the synchronous channel: not a reply.
                _ => continue,
            }
        }
    }

    fn async_exchange(
        &mut self,
        kind: MessageType,
        control: u8,
        parameter: u32,
        payload: &[u8],
        answer: MessageType,
        wait: Duration,
    ) -> io::Result<Header> {
        self.check_alive()?;
        write_message(&mut self.asynchronous, kind, control, parameter, payload)
            .map_err(|e| self.context(e, &format!("sending {kind:?}")))?;
        let deadline = Instant::now() + wait;
        self.asynchronous
            .set_read_timeout(Some(wait.max(Duration::from_millis(1))))?;
        let result = expect(
            &mut self.asynchronous,
            &mut self.async_reader,
            &[answer],
            deadline,
        );
        self.asynchronous.set_read_timeout(Some(self.timeout))?;
        result
            .map(|(header, _)| header)
            .map_err(|e| self.context(e, &format!("waiting for {answer:?}")))
    }

    /// Take the exclusive lock, waiting at most `wait` for another client to release it;
    /// `Ok(false)` when it was not granted in time.
    pub fn lock(&mut self, wait: Duration) -> io::Result<bool> {
        self.request_lock(&[], wait)
    }

    /// Take a shared lock named `lock_string` (IVI-6.1: an AsyncLock request whose payload is
    /// the lock string; sessions asking with the same string share it, VISA's
    /// `VI_SHARED_LOCK` with a key), waiting at most `wait`; `Ok(false)` when it was not
    /// granted in time (another session holds the exclusive lock, or a shared lock under
    /// another string). An empty string would ask for the exclusive lock, so it is refused.
    pub fn lock_shared(&mut self, lock_string: &str, wait: Duration) -> io::Result<bool> {
        if lock_string.is_empty() || lock_string.len() > MAX_LOCK_STRING {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{}: a shared lock's string must be 1 to {MAX_LOCK_STRING} bytes, not {}",
                    self.name,
                    lock_string.len()
                ),
            ));
        }
        self.request_lock(lock_string.as_bytes(), wait)
    }

    fn request_lock(&mut self, lock_string: &[u8], wait: Duration) -> io::Result<bool> {
        let ms = u32::try_from(wait.as_millis()).unwrap_or(u32::MAX);
        let header = self.async_exchange(
            MessageType::AsyncLock,
            lock::REQUEST,
            ms,
            lock_string,
            MessageType::AsyncLockResponse,
            wait + self.timeout,
        )?;
        match header.control {
            // IVI-6.1 answers a granted request with 1; 2 (the code of a shared release) is
            // taken as granted too, as some servers send it for a shared grant.
            lock::SUCCESS | lock::SUCCESS_SHARED => Ok(true),
            lock::FAILURE => Ok(false),
            code => Err(io::Error::other(format!(
                "{}: the lock request was answered with code {code} (an invalid request)",
                self.name
            ))),
        }
    }

    /// Release this session's lock: the exclusive one if it holds it, else its shared one
    /// (the server says which); an error when this session held none.
    pub fn unlock(&mut self) -> io::Result<Released> {
        let last = self
            .last_message_id
            .unwrap_or(FIRST_MESSAGE_ID.wrapping_sub(2));
        let header = self.async_exchange(
            MessageType::AsyncLock,
            lock::RELEASE,
            last,
            &[],
            MessageType::AsyncLockResponse,
            self.timeout,
        )?;
        match header.control {
            lock::SUCCESS => Ok(Released::Exclusive),
            lock::SUCCESS_SHARED => Ok(Released::Shared),
            code => Err(io::Error::other(format!(
                "{}: releasing the lock was answered with code {code} (this session held no lock)",
                self.name
            ))),
        }
    }

    /// AsyncLockInfo: whether any session holds the exclusive lock, and how many sessions
    /// hold a lock of either kind.
    pub fn lock_info(&mut self) -> io::Result<LockInfo> {
        let header = self.async_exchange(
            MessageType::AsyncLockInfo,
            0,
            0,
            &[],
            MessageType::AsyncLockInfoResponse,
            self.timeout,
        )?;
        Ok(LockInfo {
            exclusive_held: header.control != 0,
            holders: header.parameter,
        })
    }

    /// The status byte, through AsyncStatusQuery.
    pub fn status_byte(&mut self) -> io::Result<u8> {
        let rmt = u8::from(self.rmt_delivered);
        let id = self.last_message_id.unwrap_or(FIRST_MESSAGE_ID);
        let header = self.async_exchange(
            MessageType::AsyncStatusQuery,
            rmt,
            id,
            &[],
            MessageType::AsyncStatusResponse,
            self.timeout,
        )?;
        Ok(header.control)
    }
}

impl Read for HislipTransport {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        if !self.outgoing.is_empty() {
            self.send_outgoing(true)?;
        }
        if self.reply_at >= self.reply.len() {
            self.fetch()?;
        }
        let available = &self.reply[self.reply_at..];
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.reply_at += n;
        if self.reply_at == self.reply.len() && self.reply_is_end {
            self.rmt_delivered = true;
        }
        Ok(n)
    }
}

impl Write for HislipTransport {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.outgoing.extend_from_slice(buf);
        if self.outgoing.last() == Some(&b'\n') {
            self.send_outgoing(true)?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.outgoing.is_empty() {
            return Ok(());
        }
        self.send_outgoing(true)
    }
}

impl Transport for HislipTransport {
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        if timeout.is_zero() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the timeout must be longer than zero",
            ));
        }
        self.timeout = timeout;
        for stream in [&self.sync, &self.asynchronous] {
            stream.set_read_timeout(Some(timeout))?;
            stream.set_write_timeout(Some(timeout))?;
        }
        Ok(())
    }

    fn timeout(&self) -> Duration {
        self.timeout
    }

    /// The HiSLIP device clear (see the module documentation).
    fn clear(&mut self) -> io::Result<()> {
        self.outgoing.clear();
        self.reply.clear();
        self.reply_at = 0;
        let acknowledge = self.async_exchange(
            MessageType::AsyncDeviceClear,
            0,
            0,
            &[],
            MessageType::AsyncDeviceClearAcknowledge,
            self.timeout,
        )?;
        // Ask for the features the server prefers (its acknowledge's control code).
        write_message(
            &mut self.sync,
            MessageType::DeviceClearComplete,
            acknowledge.control,
            0,
            &[],
        )
        .map_err(|e| self.context(e, "sending DeviceClearComplete"))?;
        let deadline = Instant::now() + self.timeout;
        let max_payload = CLIENT_MAX_MESSAGE.max(self.server_max_message);
        loop {
            if Instant::now() > deadline {
                return Err(io::Error::new(
                    io::ErrorKind::TimedOut,
                    format!("{}: no DeviceClearAcknowledge in time", self.name),
                ));
            }
            match self.sync_reader.poll(&mut self.sync, max_payload) {
                Ok(Some((header, _))) if header.kind == MessageType::DeviceClearAcknowledge => {
                    break;
                }
                // Stale replies flushed out by the clear.
                Ok(_) => continue,
                Err(e) => return Err(self.context(e, "waiting for DeviceClearAcknowledge")),
            }
        }
        self.next_message_id = FIRST_MESSAGE_ID;
        self.last_message_id = None;
        self.rmt_delivered = false;
        Ok(())
    }

    fn describe(&self) -> String {
        self.name.clone()
    }
}
