//! The VXI-11 host side: ask the portmapper for the DEVICE_CORE port (or take the port the
//! resource names), create a link to the instrument, and move SCPI through device_write and
//! device_read as a message transport.
//!
//! Writing is buffered and sent as one device_write with END when the bytes end in a newline or
//! on `flush` (in pieces of the server's maxRecvSize, END on the last). Each read that finds no
//! buffered reply sends one device_read with the transport's timeout as io_timeout; the server
//! answers with data and reason bits (END, termChar, request count), or error 15 when the
//! instrument said nothing in time, which is `TimedOut` here. The socket waits a little longer
//! than io_timeout; a server that does not answer even then gets a device_abort on the abort
//! channel (DEVICE_ASYNC) and the late reply, matched by transaction id, is skipped.
//! `clear` is device_clear; dropping the transport destroys the link.

use super::messages::{
    self, CreateLink, CreateLinkResponse, DEVICE_ASYNC_PROGRAM, DEVICE_ASYNC_VERSION,
    DEVICE_CORE_PROGRAM, DEVICE_CORE_VERSION, DeviceRead, DeviceReadResponse, DeviceWrite,
    DeviceWriteResponse, FLAG_END, Generic, REASON_END, describe_error, error,
};
use super::portmap::{IPPROTO_TCP, Mapping, PMAPPROC_GETPORT, PORTMAP_PROGRAM, PORTMAP_VERSION};
use super::record_io::{RecordReader, write_record};
use super::rpc::{CallHeader, ReplyBody, decode_reply, encode_call};
use crate::device::transport::Transport;
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// Bytes asked for per device_read: a waveform chunk moves in few calls.
const READ_REQUEST_BYTES: usize = 1 << 20;
/// Room for the RPC and Device_ReadResp headers around the data of one reply.
const REPLY_OVERHEAD: usize = 256;
/// Bytes per device_write when the server's maxRecvSize is larger (or 0, "unknown").
const WRITE_CHUNK_BYTES: usize = 1 << 20;
/// How much longer than io_timeout the socket waits for the server's own timeout reply.
const REPLY_GRACE: Duration = Duration::from_secs(1);
/// How long closing the link and aborting may take.
const SHORT_CALL: Duration = Duration::from_millis(500);

/// Why a VXI-11 link could not be made.
#[derive(Debug, thiserror::Error)]
pub enum Vxi11OpenError {
    #[error("{resource}: cannot resolve the host `{host}`: {source}")]
    Resolve {
        resource: String,
        host: String,
        #[source]
        source: io::Error,
    },
    #[error(
        "{resource}: cannot reach the portmapper at {address} ({source}; VXI-11 instruments answer there on port 111; for a mock on another port set TPRF_VXI11_PORTMAPPER_PORT or name the core port as HOST,PORT)"
    )]
    Portmapper {
        resource: String,
        address: SocketAddr,
        #[source]
        source: io::Error,
    },
    #[error(
        "{resource}: the portmapper at {address} knows no VXI-11 core program (DEVICE_CORE 0x0607AF, version 1, TCP): is this a VXI-11 instrument?"
    )]
    NotRegistered {
        resource: String,
        address: SocketAddr,
    },
    #[error("{resource}: cannot connect to the VXI-11 core channel at {address}: {source}")]
    Core {
        resource: String,
        address: SocketAddr,
        #[source]
        source: io::Error,
    },
    #[error("{resource}: the instrument refused a link to `{device}`: error {code} ({})", describe_error(*code))]
    Refused {
        resource: String,
        device: String,
        code: i32,
    },
    #[error("the timeout must be longer than zero")]
    ZeroTimeout,
}

/// One RPC client connection: a socket, its record reader, and the next transaction id.
struct RpcChannel {
    stream: TcpStream,
    records: RecordReader,
    program: u32,
    version: u32,
    next_xid: u32,
}

impl RpcChannel {
    fn connect(
        address: SocketAddr,
        program: u32,
        version: u32,
        timeout: Duration,
    ) -> io::Result<Self> {
        let stream = TcpStream::connect_timeout(&address, timeout)?;
        stream.set_nodelay(true)?;
        stream.set_read_timeout(Some(timeout))?;
        stream.set_write_timeout(Some(timeout))?;
        Ok(RpcChannel {
            stream,
            records: RecordReader::new(),
            program,
            version,
            // Any start will do (RFC 5531 only asks that a client's xids differ); a fixed
            // one keeps runs reproducible.
            next_xid: 0x7470_7266,
        })
    }

    fn set_wait(&mut self, wait: Duration) -> io::Result<()> {
        self.stream.set_read_timeout(Some(wait))?;
        self.stream.set_write_timeout(Some(wait))
    }

    /// Send one call and return its results; replies to earlier calls (late answers to calls
    /// given up on) are skipped. `reply_limit` bounds the reply record.
    fn call(
        &mut self,
        procedure: u32,
        args: &[u8],
        reply_limit: usize,
    ) -> Result<Vec<u8>, CallError> {
        let xid = self.next_xid;
        self.next_xid = self.next_xid.wrapping_add(1);
        let header = CallHeader {
            xid,
            program: self.program,
            version: self.version,
            procedure,
        };
        write_record(&mut self.stream, &encode_call(header, args)).map_err(CallError::Io)?;
        loop {
            let record = match self.records.poll(&mut self.stream, reply_limit) {
                Ok(Some(record)) => record,
                Ok(None) => continue,
                Err(e) => return Err(CallError::Io(e)),
            };
            let reply = decode_reply(&record).map_err(|e| CallError::Protocol(e.to_string()))?;
            if reply.xid != xid {
                continue;
            }
            return match reply.body {
                ReplyBody::Success(results) => Ok(results.to_vec()),
                other => Err(CallError::Protocol(other.problem().unwrap_or_default())),
            };
        }
    }
}

/// Why one call failed.
#[derive(Debug)]
enum CallError {
    Io(io::Error),
    /// The reply was not what ONC RPC or VXI-11 says (or the server refused the call).
    Protocol(String),
}

impl CallError {
    fn into_io(self, name: &str, doing: &str) -> io::Error {
        match self {
            CallError::Io(e) => {
                let kind = match e.kind() {
                    io::ErrorKind::WouldBlock => io::ErrorKind::TimedOut,
                    kind => kind,
                };
                io::Error::new(kind, format!("{name}: {doing}: {e}"))
            }
            CallError::Protocol(why) => io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{name}: {doing}: {why}"),
            ),
        }
    }
}

fn resolve(resource: &str, host: &str, port: u16) -> Result<Vec<SocketAddr>, Vxi11OpenError> {
    (host, port)
        .to_socket_addrs()
        .map(|a| a.collect())
        .map_err(|source| Vxi11OpenError::Resolve {
            resource: resource.to_string(),
            host: host.to_string(),
            source,
        })
}

/// Ask the portmapper at `host:portmapper_port` for the TCP port of DEVICE_CORE version 1.
pub fn lookup_core_port(
    resource: &str,
    host: &str,
    portmapper_port: u16,
    timeout: Duration,
) -> Result<(SocketAddr, u16), Vxi11OpenError> {
    let mut last = None;
    for address in resolve(resource, host, portmapper_port)? {
        let result = RpcChannel::connect(address, PORTMAP_PROGRAM, PORTMAP_VERSION, timeout)
            .map_err(CallError::Io)
            .and_then(|mut channel| {
                let mapping = Mapping {
                    program: DEVICE_CORE_PROGRAM,
                    version: DEVICE_CORE_VERSION,
                    protocol: IPPROTO_TCP,
                    port: 0,
                };
                channel.call(PMAPPROC_GETPORT, &mapping.encode(), 64)
            });
        match result {
            Ok(results) => {
                let port = super::portmap::decode_port(&results).unwrap_or(0);
                return match u16::try_from(port) {
                    Ok(port) if port != 0 => Ok((address, port)),
                    _ => Err(Vxi11OpenError::NotRegistered {
                        resource: resource.to_string(),
                        address,
                    }),
                };
            }
            Err(e) => {
                last = Some(Vxi11OpenError::Portmapper {
                    resource: resource.to_string(),
                    address,
                    source: e.into_io(resource, "GETPORT"),
                })
            }
        }
    }
    Err(last.unwrap_or_else(|| Vxi11OpenError::Resolve {
        resource: resource.to_string(),
        host: host.to_string(),
        source: io::Error::new(io::ErrorKind::NotFound, "no address"),
    }))
}

/// Where the core channel is: found through the portmapper, or named.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CorePort {
    Portmapper(u16),
    Direct(u16),
}

/// A link to one VXI-11 instrument.
pub struct Vxi11Transport {
    core: RpcChannel,
    core_address: SocketAddr,
    link: i32,
    abort_port: u16,
    max_receive_size: usize,
    timeout: Duration,
    outgoing: Vec<u8>,
    reply: Vec<u8>,
    reply_at: usize,
    reply_ended: bool,
    name: String,
}

impl Vxi11Transport {
    /// Reach `host`'s core channel (through its portmapper, or at the port named) and create a
    /// link to `device` (`inst0`).
    pub fn open(
        resource: &str,
        host: &str,
        core_port: CorePort,
        device: &str,
        timeout: Duration,
    ) -> Result<Self, Vxi11OpenError> {
        if timeout.is_zero() {
            return Err(Vxi11OpenError::ZeroTimeout);
        }
        let addresses = match core_port {
            CorePort::Portmapper(port) => {
                let (mapper, core) = lookup_core_port(resource, host, port, timeout)?;
                vec![SocketAddr::new(mapper.ip(), core)]
            }
            CorePort::Direct(port) => resolve(resource, host, port)?,
        };
        let mut last = None;
        for address in addresses {
            match RpcChannel::connect(address, DEVICE_CORE_PROGRAM, DEVICE_CORE_VERSION, timeout) {
                Ok(core) => return Self::create_link(core, address, resource, device, timeout),
                Err(source) => {
                    last = Some(Vxi11OpenError::Core {
                        resource: resource.to_string(),
                        address,
                        source,
                    })
                }
            }
        }
        Err(last.unwrap_or(Vxi11OpenError::ZeroTimeout))
    }

    fn create_link(
        mut core: RpcChannel,
        address: SocketAddr,
        resource: &str,
        device: &str,
        timeout: Duration,
    ) -> Result<Self, Vxi11OpenError> {
        let params = CreateLink {
            // Identifies this client in the server's logs only (VXI-11 B.6.1: "for use by
            // the device"); the process id keeps two tprf clients apart.
            client_id: std::process::id() as i32 & 0x7fff_ffff,
            lock_device: false,
            lock_timeout_ms: 0,
            device: device.to_string(),
        };
        let core_error = |source: io::Error| Vxi11OpenError::Core {
            resource: resource.to_string(),
            address,
            source,
        };
        let results = core
            .call(messages::CREATE_LINK, &params.encode(), 64)
            .map_err(|e| core_error(e.into_io(resource, "create_link")))?;
        let response = CreateLinkResponse::decode(&results)
            .map_err(|e| core_error(io::Error::new(io::ErrorKind::InvalidData, e)))?;
        if response.error != error::NO_ERROR {
            return Err(Vxi11OpenError::Refused {
                resource: resource.to_string(),
                device: device.to_string(),
                code: response.error,
            });
        }
        let max_receive_size = match response.max_receive_size as usize {
            0 => WRITE_CHUNK_BYTES,
            n => n.min(WRITE_CHUNK_BYTES),
        };
        let mut transport = Vxi11Transport {
            core,
            core_address: address,
            link: response.link,
            abort_port: response.abort_port,
            max_receive_size,
            timeout,
            outgoing: Vec::new(),
            reply: Vec::new(),
            reply_at: 0,
            reply_ended: false,
            name: resource.to_string(),
        };
        transport
            .core
            .set_wait(timeout + REPLY_GRACE)
            .map_err(core_error)?;
        Ok(transport)
    }

    pub fn renamed(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The link id the server gave.
    pub fn link(&self) -> i32 {
        self.link
    }

    /// Whether the last reply read ended the instrument's message (reason END).
    pub fn reply_ended_message(&self) -> bool {
        self.reply_ended
    }

    fn timeout_ms(&self) -> u32 {
        u32::try_from(self.timeout.as_millis()).unwrap_or(u32::MAX)
    }

    fn device_error(&self, doing: &str, code: i32) -> io::Error {
        let kind = match code {
            error::IO_TIMEOUT => io::ErrorKind::TimedOut,
            error::INVALID_LINK | error::CHANNEL_NOT_ESTABLISHED => io::ErrorKind::NotConnected,
            _ => io::ErrorKind::Other,
        };
        io::Error::new(
            kind,
            format!(
                "{}: {doing}: the instrument answered error {code} ({})",
                self.name,
                describe_error(code)
            ),
        )
    }

    /// A call on the core channel; a socket that gave up waiting asks the server to abort
    /// what it is doing, so the link is usable again.
    fn core_call(
        &mut self,
        procedure: u32,
        args: &[u8],
        limit: usize,
        doing: &str,
    ) -> io::Result<Vec<u8>> {
        match self.core.call(procedure, args, limit) {
            Ok(results) => Ok(results),
            Err(CallError::Io(e))
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                let aborted = self.abort().is_ok();
                Err(io::Error::new(
                    io::ErrorKind::TimedOut,
                    format!(
                        "{}: {doing}: no reply within {:.1} s ({})",
                        self.name,
                        (self.timeout + REPLY_GRACE).as_secs_f64(),
                        if aborted {
                            "device_abort sent on the abort channel"
                        } else {
                            "the abort channel did not answer either"
                        }
                    ),
                ))
            }
            Err(e) => Err(e.into_io(&self.name, doing)),
        }
    }

    /// device_abort on the DEVICE_ASYNC channel: ends an operation in progress on this link.
    pub fn abort(&mut self) -> io::Result<()> {
        let address = SocketAddr::new(self.core_address.ip(), self.abort_port);
        let mut channel = RpcChannel::connect(
            address,
            DEVICE_ASYNC_PROGRAM,
            DEVICE_ASYNC_VERSION,
            SHORT_CALL,
        )?;
        let results = channel
            .call(
                messages::DEVICE_ABORT,
                &messages::encode_link(self.link),
                64,
            )
            .map_err(|e| e.into_io(&self.name, "device_abort"))?;
        match messages::decode_error(&results) {
            Ok(error::NO_ERROR) => Ok(()),
            Ok(code) => Err(self.device_error("device_abort", code)),
            Err(e) => Err(io::Error::new(io::ErrorKind::InvalidData, e)),
        }
    }

    fn send_outgoing(&mut self, end: bool) -> io::Result<()> {
        let data = std::mem::take(&mut self.outgoing);
        let chunks: Vec<&[u8]> = data.chunks(self.max_receive_size.max(1)).collect();
        let count = chunks.len();
        for (i, chunk) in chunks.into_iter().enumerate() {
            let last = i + 1 == count;
            let params = DeviceWrite {
                link: self.link,
                io_timeout_ms: self.timeout_ms(),
                lock_timeout_ms: 0,
                flags: if last && end { FLAG_END } else { 0 },
                data: chunk,
            };
            let results =
                self.core_call(messages::DEVICE_WRITE, &params.encode(), 64, "device_write")?;
            let response = DeviceWriteResponse::decode(&results)
                .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))?;
            if response.error != error::NO_ERROR {
                return Err(self.device_error("device_write", response.error));
            }
            if response.size as usize != chunk.len() {
                return Err(io::Error::other(format!(
                    "{}: device_write: the instrument took {} of {} bytes",
                    self.name,
                    response.size,
                    chunk.len()
                )));
            }
        }
        Ok(())
    }

    /// One device_read of up to `want` bytes into the reply buffer.
    fn fetch(&mut self, want: usize) -> io::Result<()> {
        let request = want.clamp(1, READ_REQUEST_BYTES);
        let deadline = Instant::now() + self.timeout;
        loop {
            let params = DeviceRead {
                link: self.link,
                request_size: request as u32,
                io_timeout_ms: self.timeout_ms(),
                lock_timeout_ms: 0,
                flags: 0,
                term_char: 0,
            };
            let results = self.core_call(
                messages::DEVICE_READ,
                &params.encode(),
                request + REPLY_OVERHEAD,
                "device_read",
            )?;
            let response = DeviceReadResponse::decode(&results, request).map_err(|e| {
                io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("{}: device_read reply: {e}", self.name),
                )
            })?;
            if response.error != error::NO_ERROR {
                return Err(self.device_error("device_read", response.error));
            }
            self.reply_ended = response.reason & REASON_END != 0;
            if !response.data.is_empty() {
                self.reply.clear();
                self.reply.extend_from_slice(response.data);
                self.reply_at = 0;
                return Ok(());
            }
            // An empty message is no reply to hand out: ask again while time is left.
            if Instant::now() >= deadline {
                return Err(self.device_error("device_read", error::IO_TIMEOUT));
            }
        }
    }
}

impl Read for Vxi11Transport {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        if !self.outgoing.is_empty() {
            self.send_outgoing(true)?;
        }
        if self.reply_at >= self.reply.len() {
            self.fetch(buf.len())?;
        }
        let available = &self.reply[self.reply_at..];
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.reply_at += n;
        Ok(n)
    }
}

impl Write for Vxi11Transport {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.outgoing.extend_from_slice(buf);
        if self.outgoing.last() == Some(&b'\n') {
            self.send_outgoing(true)?;
        } else if self.outgoing.len() >= self.max_receive_size {
            // A long message goes out in pieces without END; the rest follows.
            let keep = self.outgoing.split_off(self.max_receive_size);
            self.send_outgoing(false)?;
            self.outgoing = keep;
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

impl Transport for Vxi11Transport {
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        if timeout.is_zero() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the timeout must be longer than zero",
            ));
        }
        self.timeout = timeout;
        self.core.set_wait(timeout + REPLY_GRACE)
    }

    fn timeout(&self) -> Duration {
        self.timeout
    }

    /// device_clear: the instrument drops its input and output queues; so does this side.
    fn clear(&mut self) -> io::Result<()> {
        self.outgoing.clear();
        self.reply.clear();
        self.reply_at = 0;
        let params = Generic {
            link: self.link,
            flags: 0,
            lock_timeout_ms: 0,
            io_timeout_ms: self.timeout_ms(),
        };
        let results =
            self.core_call(messages::DEVICE_CLEAR, &params.encode(), 64, "device_clear")?;
        match messages::decode_error(&results) {
            Ok(error::NO_ERROR) => Ok(()),
            Ok(code) => Err(self.device_error("device_clear", code)),
            Err(e) => Err(io::Error::new(io::ErrorKind::InvalidData, e)),
        }
    }

    fn describe(&self) -> String {
        self.name.clone()
    }
}

impl Drop for Vxi11Transport {
    /// destroy_link, briefly: a server that does not answer frees the link when the socket
    /// closes.
    fn drop(&mut self) {
        if self.core.set_wait(SHORT_CALL).is_ok() {
            let _ = self.core.call(
                messages::DESTROY_LINK,
                &messages::encode_link(self.link),
                64,
            );
        }
    }
}
