//! The mock scope as a VXI-11 instrument: a portmapper (GETPORT answers where DEVICE_CORE and
//! DEVICE_ASYNC listen), the core channel (create_link gives each link a fresh instrument;
//! device_write, device_read with END / termChar / request-count reasons, device_readstb,
//! device_clear, device_lock and device_unlock, destroy_link) and the abort channel
//! (device_abort ends a device_read that is waiting).
//!
//! The bounds of the raw socket hold here too: every connection goes through the shared
//! accept loop (a bounded number, the stalled one evicted when full), a record begun must be
//! finished within the line deadline, a silent connection is closed after the idle timeout, a
//! record may not exceed maxRecvSize plus the RPC headers, a connection holds at most
//! [`MAX_LINKS_PER_CONNECTION`] links, and a device_read waits at most the idle timeout
//! whatever io_timeout it asks for.

use super::server::{
    Connection, FramedDeadlines, Handler, Instrument, InstrumentFactory, ServerLimits, TICK,
    accept_loop, is_tick,
};
use crate::device::transport::vxi11::messages::{
    self as m, CreateLink, CreateLinkResponse, DEVICE_ASYNC_PROGRAM, DEVICE_ASYNC_VERSION,
    DEVICE_CORE_PROGRAM, DEVICE_CORE_VERSION, DeviceRead, DeviceReadResponse, DeviceWrite,
    DeviceWriteResponse, Generic, Lock, ReadStbResponse, error,
};
use crate::device::transport::vxi11::portmap::{
    self, IPPROTO_TCP, Mapping, PMAPPROC_GETPORT, PMAPPROC_NULL, PORTMAP_PROGRAM, PORTMAP_VERSION,
};
use crate::device::transport::vxi11::record_io::{RecordReader, write_record};
use crate::device::transport::vxi11::rpc::{
    Call, RPC_VERSION, Reply, ReplyBody, decode_call, encode_reply,
};
use std::collections::HashMap;
use std::io::{self, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread;
use std::time::{Duration, Instant};

/// The most data one device_write may carry and one device_read return (maxRecvSize).
pub const MAX_RECEIVE_SIZE: u32 = 1 << 20;
/// RPC and VXI-11 headers around the data of a record.
const RECORD_OVERHEAD: usize = 512;
/// Links one connection may hold at once.
pub const MAX_LINKS_PER_CONNECTION: usize = 4;
/// How long a lock wait may last, whatever lock_timeout asks (the mock's bound).
const MAX_LOCK_WAIT: Duration = Duration::from_secs(30);
/// How often a waiting device_read or lock looks again.
const POLL: Duration = Duration::from_millis(2);
/// A reply that stops arriving for this long is sent as far as it came, without END.
const SETTLE: Duration = Duration::from_millis(50);

/// The three listening ports of a VXI-11 mock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Vxi11Ports {
    pub portmapper: u16,
    pub core: u16,
    pub abort: u16,
}

/// What the core and abort channels share: link ids, the lock, the abort requests.
#[derive(Default)]
struct Shared {
    next_link: AtomicI32,
    /// The link holding the device lock.
    lock: Mutex<Option<i32>>,
    /// Every open link's abort flag, set by device_abort.
    aborts: Mutex<HashMap<i32, Arc<AtomicBool>>>,
}

impl Shared {
    fn lock_holder(&self) -> std::sync::MutexGuard<'_, Option<i32>> {
        self.lock.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Whether `link` may operate: the device is unlocked or locked by it; with waitlock, wait
    /// up to `lock_timeout_ms` for the holder to let go.
    fn may_operate(&self, link: i32, flags: i32, lock_timeout_ms: u32) -> bool {
        let deadline = Instant::now()
            + if flags & m::FLAG_WAIT_LOCK != 0 {
                Duration::from_millis(u64::from(lock_timeout_ms)).min(MAX_LOCK_WAIT)
            } else {
                Duration::ZERO
            };
        loop {
            match *self.lock_holder() {
                None => return true,
                Some(holder) if holder == link => return true,
                Some(_) => {}
            }
            if Instant::now() >= deadline {
                return false;
            }
            thread::sleep(POLL);
        }
    }

    fn take_lock(&self, link: i32, flags: i32, lock_timeout_ms: u32) -> i32 {
        let deadline = Instant::now()
            + if flags & m::FLAG_WAIT_LOCK != 0 {
                Duration::from_millis(u64::from(lock_timeout_ms)).min(MAX_LOCK_WAIT)
            } else {
                Duration::ZERO
            };
        loop {
            {
                let mut holder = self.lock_holder();
                match *holder {
                    None => {
                        *holder = Some(link);
                        return error::NO_ERROR;
                    }
                    // VXI-11 B.6.12: a link asking again for the lock it holds is refused.
                    Some(h) if h == link => return error::DEVICE_LOCKED,
                    Some(_) => {}
                }
            }
            if Instant::now() >= deadline {
                return error::DEVICE_LOCKED;
            }
            thread::sleep(POLL);
        }
    }

    fn release(&self, link: i32) -> i32 {
        let mut holder = self.lock_holder();
        if *holder == Some(link) {
            *holder = None;
            error::NO_ERROR
        } else {
            error::NO_LOCK_HELD
        }
    }
}

/// One link: its instrument and the bytes it answered that are not sent yet.
struct Link {
    instrument: Box<dyn Instrument>,
    pending: Vec<u8>,
    abort: Arc<AtomicBool>,
    /// The instrument hung up (its read saw the end): the connection is closed.
    gone: bool,
}

impl Link {
    /// Pull what the instrument has, up to `want` bytes held.
    fn pull(&mut self, want: usize) -> bool {
        let mut got_any = false;
        let mut chunk = [0u8; 64 * 1024];
        while self.pending.len() < want {
            let room = (want - self.pending.len()).min(chunk.len());
            match self.instrument.read(&mut chunk[..room]) {
                Ok(0) => {
                    self.gone = true;
                    break;
                }
                Ok(n) => {
                    self.pending.extend_from_slice(&chunk[..n]);
                    got_any = true;
                }
                Err(_) => break,
            }
        }
        got_any
    }

    /// Throw away every answer not yet read (device_clear).
    fn clear(&mut self) {
        self.pending.clear();
        let mut chunk = [0u8; 64 * 1024];
        // Bounded: the mock's queue is bounded, and a stalled instrument times out at once.
        for _ in 0..4096 {
            match self.instrument.read(&mut chunk) {
                Ok(0) => {
                    self.gone = true;
                    break;
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }
}

/// Start a VXI-11 mock on the three listeners (the portmapper's, the core channel's, the abort
/// channel's), each link driving a fresh instrument from `make`. The accept loops run on their
/// own threads until `stop` is set; the ports are returned at once.
pub fn serve_vxi11(
    portmapper: TcpListener,
    core: TcpListener,
    abort: TcpListener,
    make: InstrumentFactory,
    limits: ServerLimits,
    stop: Arc<AtomicBool>,
) -> io::Result<Vxi11Ports> {
    let ports = Vxi11Ports {
        portmapper: portmapper.local_addr()?.port(),
        core: core.local_addr()?.port(),
        abort: abort.local_addr()?.port(),
    };
    let shared = Arc::new(Shared {
        next_link: AtomicI32::new(1),
        ..Shared::default()
    });
    let mapper: Handler = Arc::new(move |stream, connection| {
        serve_rpc(stream, &connection, &limits, |call| {
            portmapper_call(call, ports)
        })
    });
    let core_handler: Handler = {
        let shared = shared.clone();
        Arc::new(move |stream, connection| {
            let mut links: HashMap<i32, Link> = HashMap::new();
            let result = serve_rpc(stream, &connection, &limits, |call| {
                core_call(call, &mut links, &shared, &make, ports.abort, &limits)
            });
            for (id, _) in links.drain() {
                shared.release(id);
                shared
                    .aborts
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .remove(&id);
            }
            result
        })
    };
    let abort_handler: Handler = {
        let shared = shared.clone();
        Arc::new(move |stream, connection| {
            serve_rpc(stream, &connection, &limits, |call| {
                abort_call(call, &shared)
            })
        })
    };
    for (listener, handler) in [
        (portmapper, mapper),
        (core, core_handler),
        (abort, abort_handler),
    ] {
        let stop = stop.clone();
        thread::spawn(move || {
            if let Err(e) = accept_loop(listener, limits, stop, handler) {
                eprintln!("mock-scope: VXI-11 listener failed: {e}");
            }
        });
    }
    Ok(ports)
}

/// What a call handler answers: a reply to send, or the end of the connection (the
/// instrument hung up).
enum Answer {
    Reply(Vec<u8>),
    HangUp,
}

fn success(xid: u32, results: Vec<u8>) -> Answer {
    Answer::Reply(encode_reply(&Reply {
        xid,
        body: ReplyBody::Success(&results),
    }))
}

fn refuse(xid: u32, body: ReplyBody<'_>) -> Answer {
    Answer::Reply(encode_reply(&Reply { xid, body }))
}

/// Serve RPC records on one connection until the client leaves, a deadline passes, or the
/// handler hangs up.
fn serve_rpc(
    mut stream: TcpStream,
    connection: &Connection,
    limits: &ServerLimits,
    mut handle: impl FnMut(&Call<'_>) -> Answer,
) -> io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(TICK))?;
    stream.set_write_timeout(Some(limits.write_timeout))?;
    stream.set_nodelay(true)?;
    let mut records = RecordReader::new();
    let mut deadlines = FramedDeadlines::new();
    let limit = MAX_RECEIVE_SIZE as usize + RECORD_OVERHEAD;
    loop {
        let record = match records.poll(&mut stream, limit) {
            Ok(Some(record)) => record,
            Ok(None) => {
                deadlines.check(records.has_partial(), limits, connection)?;
                continue;
            }
            Err(e) if is_tick(&e) => {
                deadlines.check(records.has_partial(), limits, connection)?;
                continue;
            }
            Err(e) if e.kind() == io::ErrorKind::UnexpectedEof && !records.has_partial() => {
                return Ok(());
            }
            Err(e) => return Err(e),
        };
        deadlines.message(connection);
        let answer = match decode_call(&record) {
            // Not even a call header: nothing to answer, the stream is not RPC.
            Err(e) => {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("not an RPC call: {e}"),
                ));
            }
            Ok(call) if call.rpc_version != RPC_VERSION => refuse(
                call.header.xid,
                ReplyBody::RpcMismatch {
                    low: RPC_VERSION,
                    high: RPC_VERSION,
                },
            ),
            Ok(call) => handle(&call),
        };
        match answer {
            Answer::Reply(reply) => {
                connection.set_writing(true);
                let written = write_record(&mut stream, &reply);
                connection.set_writing(false);
                written?;
                connection.note_progress();
            }
            Answer::HangUp => return Ok(()),
        }
    }
}

/// The portmapper's reply to one call message as a UDP datagram carries it (no record
/// marking); `None` for bytes that are not a call, which get no answer.
pub fn portmapper_reply(message: &[u8], ports: Vxi11Ports) -> Option<Vec<u8>> {
    let call = decode_call(message).ok()?;
    let answer = if call.rpc_version != RPC_VERSION {
        refuse(
            call.header.xid,
            ReplyBody::RpcMismatch {
                low: RPC_VERSION,
                high: RPC_VERSION,
            },
        )
    } else {
        portmapper_call(&call, ports)
    };
    match answer {
        Answer::Reply(reply) => Some(reply),
        Answer::HangUp => None,
    }
}

fn portmapper_call(call: &Call<'_>, ports: Vxi11Ports) -> Answer {
    let xid = call.header.xid;
    if call.header.program != PORTMAP_PROGRAM {
        return refuse(xid, ReplyBody::ProgramUnavailable);
    }
    if call.header.version != PORTMAP_VERSION {
        return refuse(
            xid,
            ReplyBody::ProgramMismatch {
                low: PORTMAP_VERSION,
                high: PORTMAP_VERSION,
            },
        );
    }
    match call.header.procedure {
        PMAPPROC_NULL => success(xid, Vec::new()),
        PMAPPROC_GETPORT => match Mapping::decode(call.args) {
            Ok(mapping) => {
                let port = match (mapping.program, mapping.version, mapping.protocol) {
                    (DEVICE_CORE_PROGRAM, DEVICE_CORE_VERSION, IPPROTO_TCP) => ports.core,
                    (DEVICE_ASYNC_PROGRAM, DEVICE_ASYNC_VERSION, IPPROTO_TCP) => ports.abort,
                    _ => 0,
                };
                success(xid, portmap::encode_port(u32::from(port)))
            }
            Err(_) => refuse(xid, ReplyBody::GarbageArgs),
        },
        // SET, UNSET, DUMP and CALLIT: this portmapper serves one fixed table.
        _ => refuse(xid, ReplyBody::ProcedureUnavailable),
    }
}

fn abort_call(call: &Call<'_>, shared: &Shared) -> Answer {
    let xid = call.header.xid;
    if call.header.program != DEVICE_ASYNC_PROGRAM {
        return refuse(xid, ReplyBody::ProgramUnavailable);
    }
    if call.header.version != DEVICE_ASYNC_VERSION {
        return refuse(xid, ReplyBody::ProgramMismatch { low: 1, high: 1 });
    }
    if call.header.procedure != m::DEVICE_ABORT {
        return refuse(xid, ReplyBody::ProcedureUnavailable);
    }
    let Ok(link) = m::decode_link(call.args) else {
        return refuse(xid, ReplyBody::GarbageArgs);
    };
    let code = match shared
        .aborts
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .get(&link)
    {
        Some(flag) => {
            flag.store(true, Ordering::Relaxed);
            error::NO_ERROR
        }
        None => error::INVALID_LINK,
    };
    success(xid, m::encode_error(code))
}

fn core_call(
    call: &Call<'_>,
    links: &mut HashMap<i32, Link>,
    shared: &Shared,
    make: &InstrumentFactory,
    abort_port: u16,
    limits: &ServerLimits,
) -> Answer {
    let xid = call.header.xid;
    if call.header.program != DEVICE_CORE_PROGRAM {
        return refuse(xid, ReplyBody::ProgramUnavailable);
    }
    if call.header.version != DEVICE_CORE_VERSION {
        return refuse(xid, ReplyBody::ProgramMismatch { low: 1, high: 1 });
    }
    let garbage = || refuse(xid, ReplyBody::GarbageArgs);
    match call.header.procedure {
        m::CREATE_LINK => {
            let Ok(params) = CreateLink::decode(call.args) else {
                return garbage();
            };
            let mut response = CreateLinkResponse {
                error: error::NO_ERROR,
                link: 0,
                abort_port,
                max_receive_size: MAX_RECEIVE_SIZE,
            };
            if !params.device.eq_ignore_ascii_case("inst0") {
                // The mock is one instrument, inst0; VXI-11 B.6.1 answers an unknown device
                // name with "device not accessible".
                response.error = error::DEVICE_NOT_ACCESSIBLE;
            } else if links.len() >= MAX_LINKS_PER_CONNECTION {
                response.error = error::OUT_OF_RESOURCES;
            } else {
                let id = shared.next_link.fetch_add(1, Ordering::Relaxed);
                if params.lock_device {
                    let code = shared.take_lock(id, m::FLAG_WAIT_LOCK, params.lock_timeout_ms);
                    if code != error::NO_ERROR {
                        response.error = code;
                        return success(xid, response.encode());
                    }
                }
                let abort = Arc::new(AtomicBool::new(false));
                shared
                    .aborts
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .insert(id, abort.clone());
                links.insert(
                    id,
                    Link {
                        instrument: make(),
                        pending: Vec::new(),
                        abort,
                        gone: false,
                    },
                );
                response.link = id;
            }
            success(xid, response.encode())
        }
        m::DEVICE_WRITE => {
            let Ok(params) = DeviceWrite::decode(call.args, MAX_RECEIVE_SIZE as usize) else {
                return garbage();
            };
            let Some(link) = links.get_mut(&params.link) else {
                return success(
                    xid,
                    DeviceWriteResponse {
                        error: error::INVALID_LINK,
                        size: 0,
                    }
                    .encode(),
                );
            };
            if !shared.may_operate(params.link, params.flags, params.lock_timeout_ms) {
                return success(
                    xid,
                    DeviceWriteResponse {
                        error: error::DEVICE_LOCKED,
                        size: 0,
                    }
                    .encode(),
                );
            }
            let mut data = params.data.to_vec();
            // END is the message terminator on VXI-11; the mock parses lines, so END adds the
            // newline a message without one lacks.
            if params.flags & m::FLAG_END != 0 && data.last() != Some(&b'\n') {
                data.push(b'\n');
            }
            if link.instrument.write_all(&data).is_err() {
                return Answer::HangUp;
            }
            success(
                xid,
                DeviceWriteResponse {
                    error: error::NO_ERROR,
                    size: params.data.len() as u32,
                }
                .encode(),
            )
        }
        m::DEVICE_READ => {
            let Ok(params) = DeviceRead::decode(call.args) else {
                return garbage();
            };
            let Some(link) = links.get_mut(&params.link) else {
                return success(xid, read_error(error::INVALID_LINK));
            };
            if !shared.may_operate(params.link, params.flags, params.lock_timeout_ms) {
                return success(xid, read_error(error::DEVICE_LOCKED));
            }
            match device_read(link, &params, limits) {
                Some(results) => success(xid, results),
                None => Answer::HangUp,
            }
        }
        m::DEVICE_READSTB => {
            let Ok(params) = Generic::decode(call.args) else {
                return garbage();
            };
            let Some(link) = links.get_mut(&params.link) else {
                return success(
                    xid,
                    ReadStbResponse {
                        error: error::INVALID_LINK,
                        status_byte: 0,
                    }
                    .encode(),
                );
            };
            link.pull(1);
            // Only MAV (bit 4, a reply waiting) is modelled here; the error-queue and event
            // bits are in `*STB?`'s answer.
            let status_byte = if link.pending.is_empty() { 0 } else { 0x10 };
            success(
                xid,
                ReadStbResponse {
                    error: error::NO_ERROR,
                    status_byte,
                }
                .encode(),
            )
        }
        m::DEVICE_CLEAR => {
            let Ok(params) = Generic::decode(call.args) else {
                return garbage();
            };
            let code = match links.get_mut(&params.link) {
                Some(link) => {
                    link.clear();
                    error::NO_ERROR
                }
                None => error::INVALID_LINK,
            };
            success(xid, m::encode_error(code))
        }
        m::DEVICE_REMOTE | m::DEVICE_LOCAL | m::DEVICE_TRIGGER => {
            let Ok(params) = Generic::decode(call.args) else {
                return garbage();
            };
            let code = if !links.contains_key(&params.link) {
                error::INVALID_LINK
            } else if call.header.procedure == m::DEVICE_TRIGGER {
                // The mock arms on :SING / :DIG and triggers on its own pulse.
                error::OPERATION_NOT_SUPPORTED
            } else {
                error::NO_ERROR
            };
            success(xid, m::encode_error(code))
        }
        m::DEVICE_LOCK => {
            let Ok(params) = Lock::decode(call.args) else {
                return garbage();
            };
            let code = if links.contains_key(&params.link) {
                shared.take_lock(params.link, params.flags, params.lock_timeout_ms)
            } else {
                error::INVALID_LINK
            };
            success(xid, m::encode_error(code))
        }
        m::DEVICE_UNLOCK => {
            let Ok(link) = m::decode_link(call.args) else {
                return garbage();
            };
            let code = if links.contains_key(&link) {
                shared.release(link)
            } else {
                error::INVALID_LINK
            };
            success(xid, m::encode_error(code))
        }
        m::DESTROY_LINK => {
            let Ok(link) = m::decode_link(call.args) else {
                return garbage();
            };
            let code = if links.remove(&link).is_some() {
                shared.release(link);
                shared
                    .aborts
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .remove(&link);
                error::NO_ERROR
            } else {
                error::INVALID_LINK
            };
            success(xid, m::encode_error(code))
        }
        // device_enable_srq, device_docmd, create_intr_chan, destroy_intr_chan: the mock has
        // no interrupt channel and no commands beyond SCPI.
        _ => refuse(xid, ReplyBody::ProcedureUnavailable),
    }
}

fn read_error(code: i32) -> Vec<u8> {
    DeviceReadResponse {
        error: code,
        reason: 0,
        data: &[],
    }
    .encode()
}

/// Wait for the instrument's answer (up to io_timeout, capped at the idle timeout), then hand
/// out up to requestSize bytes, stopping after termChar when asked. `None`: the instrument hung
/// up, so the connection ends.
fn device_read(link: &mut Link, params: &DeviceRead, limits: &ServerLimits) -> Option<Vec<u8>> {
    let request = (params.request_size as usize).clamp(1, MAX_RECEIVE_SIZE as usize);
    let wait = Duration::from_millis(u64::from(params.io_timeout_ms)).min(limits.idle_timeout);
    let deadline = Instant::now() + wait;
    link.abort.store(false, Ordering::Relaxed);
    let mut last_growth = Instant::now();
    loop {
        if link.pull(request) {
            last_growth = Instant::now();
        }
        if link.gone && link.pending.is_empty() {
            return None;
        }
        let complete = link.pending.len() >= request
            || link.pending.last() == Some(&b'\n')
            || (params.flags & m::FLAG_TERM_CHAR_SET != 0
                && link.pending.contains(&params.term_char));
        // Part of an answer that stopped coming goes out as it is, without END.
        let stalled = !link.pending.is_empty() && last_growth.elapsed() >= SETTLE;
        if complete || stalled || link.gone {
            break;
        }
        if link.abort.swap(false, Ordering::Relaxed) {
            return Some(read_error(error::ABORT));
        }
        if Instant::now() >= deadline {
            return Some(read_error(error::IO_TIMEOUT));
        }
        thread::sleep(POLL);
    }
    let mut take = link.pending.len().min(request);
    let mut reason = 0;
    if params.flags & m::FLAG_TERM_CHAR_SET != 0
        && let Some(at) = link.pending[..take]
            .iter()
            .position(|&b| b == params.term_char)
    {
        take = at + 1;
        reason |= m::REASON_TERM_CHAR;
    }
    let data: Vec<u8> = link.pending.drain(..take).collect();
    if take == request {
        reason |= m::REASON_REQUEST_COUNT;
    }
    if link.pending.is_empty() && data.last() == Some(&b'\n') {
        // The message ended unless more is already waiting behind it.
        link.pull(1);
        if link.pending.is_empty() {
            reason |= m::REASON_END;
        }
    }
    Some(
        DeviceReadResponse {
            error: error::NO_ERROR,
            reason,
            data: &data,
        }
        .encode(),
    )
}
