//! The mock scope as a HiSLIP server (IVI-6.1 version 1.0, synchronous mode): a connection
//! whose first message is Initialize becomes a session's synchronous channel, with a fresh
//! instrument; one whose first message is AsyncInitialize with that session's id becomes its
//! asynchronous channel. Data and DataEND go to the instrument; its answers come back as
//! DataEND (or Data, when an answer stops before its newline) carrying the message id of the
//! client's last message. The asynchronous channel answers AsyncMaximumMessageSize, the
//! device clear (AsyncDeviceClear, then DeviceClearComplete on the synchronous channel, which
//! drops the instrument's unread answers), AsyncLock (the exclusive lock and shared locks named
//! by a lock string, one table for all sessions, as [`LockTable`] says), AsyncLockInfo,
//! AsyncStatusQuery (MAV only) and AsyncRemoteLocalControl. An unknown message type gets an
//! Error; a malformed header, an oversized message or a wrong first message gets a FatalError
//! and the connection is closed.
//!
//! The bounds of the raw socket hold: the shared accept loop (a bounded number of connections,
//! both channels counted, the stalled one evicted when full), the first message within the
//! line deadline, every message begun finished within it, a silent session closed after the
//! idle timeout (the asynchronous channel lives while its synchronous one does), and no message
//! above [`SERVER_MAX_MESSAGE`].

use super::server::{
    Connection, FramedDeadlines, Handler, Instrument, InstrumentFactory, ServerLimits, TICK,
    accept_loop, is_tick,
};
use crate::device::transport::hislip::message::{
    HEADER_LEN, Header, MessageType, PROTOCOL_VERSION_1_0, VENDOR_ID, error, fatal, lock,
};
use crate::device::transport::hislip::message_io::{MessageReader, write_message};
use std::collections::HashMap;
use std::io::{self, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread;
use std::time::{Duration, Instant};

/// The largest message the server takes, header included (answered to
/// AsyncMaximumMessageSize); the VISA default of 1 MiB.
pub const SERVER_MAX_MESSAGE: u64 = 1 << 20;
/// How long a lock request may wait, whatever its timeout asks (the mock's bound).
const MAX_LOCK_WAIT: Duration = Duration::from_secs(30);
const POLL: Duration = Duration::from_millis(2);
/// How long a session's message may wait for another session's lock to go before the waiting
/// session is closed (the mock's bound: IVI-6.1 leaves the message unprocessed for as long as
/// the lock is held).
const MAX_LOCKED_OUT: Duration = Duration::from_secs(30);

/// One session, as both of its channels see it.
struct Session {
    /// The synchronous channel is still served.
    alive: AtomicBool,
    /// The asynchronous channel has been attached (only one may be).
    attached: AtomicBool,
    /// The last progress on the synchronous channel.
    progress: Mutex<Instant>,
    /// A reply is waiting to be read by the client (for the status byte's MAV).
    message_available: AtomicBool,
}

#[derive(Default)]
struct Sessions {
    by_id: Mutex<HashMap<u16, Arc<Session>>>,
    next_id: Mutex<u16>,
    locks: Mutex<LockTable>,
}

/// Who holds which lock, as IVI-6.1 and VISA describe them: the exclusive lock (an AsyncLock
/// request with no payload) is granted when no other session holds any lock; a shared lock (a
/// request whose payload is its lock string) when no other session holds the exclusive lock
/// and every shared holder asked with the same string. A release lets go of the session's
/// exclusive lock if it has it (answered 1), else of its shared one (answered 2); releasing
/// nothing is an error (3). Asking again for a lock held succeeds, and one release frees it
/// (VISA's nesting count is not modelled). A closed session's locks go with it. While a lock is
/// held, the synchronous channel of a session it keeps out leaves that session's messages
/// unprocessed until the lock goes (at most 30 s, then the session is closed).
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct LockTable {
    exclusive: Option<u16>,
    /// The string the shared holders agreed on, while there are any.
    shared_string: Option<Vec<u8>>,
    shared: std::collections::BTreeSet<u16>,
}

/// The longest lock string taken (VISA's key buffers are 256 bytes; the mock's bound).
pub const MAX_LOCK_STRING: usize = 256;

impl LockTable {
    /// Try to grant `id` the lock `lock_string` names (empty: exclusive); `Some(code)` to
    /// answer now (granted, or an invalid request), `None` while another session stands in
    /// the way.
    pub fn try_request(&mut self, id: u16, lock_string: &[u8]) -> Option<u8> {
        if lock_string.len() > MAX_LOCK_STRING {
            return Some(lock::ERROR);
        }
        let exclusive_elsewhere = self.exclusive.is_some_and(|h| h != id);
        if lock_string.is_empty() {
            let shared_elsewhere = self.shared.iter().any(|&h| h != id);
            if exclusive_elsewhere || shared_elsewhere {
                return None;
            }
            self.exclusive = Some(id);
            return Some(lock::SUCCESS);
        }
        let other_string = self
            .shared_string
            .as_deref()
            .is_some_and(|s| s != lock_string);
        if exclusive_elsewhere || other_string {
            return None;
        }
        self.shared_string = Some(lock_string.to_vec());
        self.shared.insert(id);
        Some(lock::SUCCESS)
    }

    /// Release `id`'s lock: its exclusive one first, else its shared one.
    pub fn release(&mut self, id: u16) -> u8 {
        if self.exclusive == Some(id) {
            self.exclusive = None;
            lock::SUCCESS
        } else if self.shared.remove(&id) {
            if self.shared.is_empty() {
                self.shared_string = None;
            }
            lock::SUCCESS_SHARED
        } else {
            lock::ERROR
        }
    }

    /// Drop every lock `id` holds (its session closed).
    pub fn release_all(&mut self, id: u16) {
        if self.exclusive == Some(id) {
            self.exclusive = None;
        }
        if self.shared.remove(&id) && self.shared.is_empty() {
            self.shared_string = None;
        }
    }

    /// Whether `id` may reach the instrument: it holds the exclusive lock, or nobody else does
    /// and it shares the shared lock or there is none.
    pub fn grants_access(&self, id: u16) -> bool {
        match self.exclusive {
            Some(holder) => holder == id,
            None => self.shared.is_empty() || self.shared.contains(&id),
        }
    }

    /// AsyncLockInfo's answer: the exclusive lock is held, and by how many sessions any lock.
    pub fn info(&self) -> (bool, u32) {
        let exclusive_only = self.exclusive.filter(|h| !self.shared.contains(h));
        let holders = self.shared.len() + usize::from(exclusive_only.is_some());
        (self.exclusive.is_some(), holders as u32)
    }
}

impl Sessions {
    fn table(&self) -> std::sync::MutexGuard<'_, HashMap<u16, Arc<Session>>> {
        self.by_id.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn locks(&self) -> std::sync::MutexGuard<'_, LockTable> {
        self.locks.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn open(&self) -> Option<(u16, Arc<Session>)> {
        let mut table = self.table();
        let mut next = self.next_id.lock().unwrap_or_else(PoisonError::into_inner);
        // Session ids 1 to 65535, the first free after the last given.
        for _ in 0..=u16::MAX {
            *next = next.wrapping_add(1).max(1);
            if let std::collections::hash_map::Entry::Vacant(slot) = table.entry(*next) {
                let session = Arc::new(Session {
                    alive: AtomicBool::new(true),
                    attached: AtomicBool::new(false),
                    progress: Mutex::new(Instant::now()),
                    message_available: AtomicBool::new(false),
                });
                slot.insert(session.clone());
                return Some((*next, session));
            }
        }
        None
    }

    fn close(&self, id: u16) {
        if let Some(session) = self.table().remove(&id) {
            session.alive.store(false, Ordering::Relaxed);
        }
        self.locks().release_all(id);
    }
}

/// Serve HiSLIP on `listener` until `stop` is set (on this thread), each session driving a
/// fresh instrument from `make`.
pub fn serve_hislip(
    listener: TcpListener,
    make: InstrumentFactory,
    limits: ServerLimits,
    stop: Arc<AtomicBool>,
) -> io::Result<()> {
    let sessions = Arc::new(Sessions::default());
    let handler: Handler = Arc::new(move |stream, connection| {
        serve_channel(stream, &connection, &limits, &sessions, &make)
    });
    accept_loop(listener, limits, stop, handler)
}

/// A channel: its socket, its reader and its deadlines.
struct Channel<'a> {
    stream: TcpStream,
    reader: MessageReader,
    deadlines: FramedDeadlines,
    connection: &'a Connection,
    limits: &'a ServerLimits,
}

impl Channel<'_> {
    fn send(
        &mut self,
        kind: MessageType,
        control: u8,
        parameter: u32,
        payload: &[u8],
    ) -> io::Result<()> {
        self.connection.set_writing(true);
        let written = write_message(&mut self.stream, kind, control, parameter, payload);
        self.connection.set_writing(false);
        written?;
        self.connection.note_progress();
        Ok(())
    }

    /// Tell the client why the connection ends, then end it.
    fn fatal(&mut self, code: u8, why: &str) -> io::Error {
        let _ = self.send(MessageType::FatalError, code, 0, why.as_bytes());
        io::Error::new(io::ErrorKind::InvalidData, why.to_string())
    }

    /// The next whole message; `Ok(None)` after a tick without one (deadlines checked), or
    /// when the client left (`Err` with `UnexpectedEof`).
    fn next(&mut self) -> io::Result<Option<(Header, Vec<u8>)>> {
        let max_payload = SERVER_MAX_MESSAGE - HEADER_LEN as u64;
        match self.reader.poll(&mut self.stream, max_payload) {
            Ok(Some(message)) => {
                self.deadlines.message(self.connection);
                Ok(Some(message))
            }
            Ok(None) => {
                self.deadlines
                    .check(self.reader.has_partial(), self.limits, self.connection)?;
                Ok(None)
            }
            Err(e) if is_tick(&e) => {
                self.deadlines
                    .check(self.reader.has_partial(), self.limits, self.connection)?;
                Ok(None)
            }
            Err(e) if e.kind() == io::ErrorKind::InvalidData => {
                // A bad prologue or an oversized payload: the stream cannot be followed.
                let code = if e.to_string().contains("prologue") {
                    fatal::POORLY_FORMED_HEADER
                } else {
                    fatal::UNIDENTIFIED
                };
                Err(self.fatal(code, &e.to_string()))
            }
            Err(e) => Err(e),
        }
    }
}

fn serve_channel(
    stream: TcpStream,
    connection: &Connection,
    limits: &ServerLimits,
    sessions: &Sessions,
    make: &InstrumentFactory,
) -> io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(TICK))?;
    stream.set_write_timeout(Some(limits.write_timeout))?;
    stream.set_nodelay(true)?;
    let mut channel = Channel {
        stream,
        reader: MessageReader::new(),
        deadlines: FramedDeadlines::new(),
        connection,
        limits,
    };
    // The first message must come within the line deadline, like a first command line.
    let started = Instant::now();
    let (header, payload) = loop {
        match channel.next() {
            Ok(Some(message)) => break message,
            Ok(None) if started.elapsed() > limits.line_deadline => {
                return Err(channel.fatal(
                    fatal::INVALID_INITIALIZATION,
                    "no Initialize or AsyncInitialize in time",
                ));
            }
            Ok(None) => continue,
            Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e),
        }
    };
    match header.kind {
        MessageType::Initialize => {
            let (client_version, _vendor) = header.parameter_halves();
            let _ = payload; // The sub-address: the mock is one instrument, whatever it is named.
            let Some((id, session)) = sessions.open() else {
                return Err(channel.fatal(fatal::TOO_MANY_CLIENTS, "no session id left"));
            };
            let version = client_version.min(PROTOCOL_VERSION_1_0);
            let result = channel
                .send(
                    MessageType::InitializeResponse,
                    0,
                    (u32::from(version) << 16) | u32::from(id),
                    &[],
                )
                .and_then(|()| serve_sync(&mut channel, id, &session, sessions, make()));
            sessions.close(id);
            result
        }
        MessageType::AsyncInitialize => {
            let id = header.parameter as u16;
            let session = sessions.table().get(&id).cloned();
            let Some(session) = session.filter(|s| !s.attached.swap(true, Ordering::Relaxed))
            else {
                return Err(channel.fatal(
                    fatal::INVALID_INITIALIZATION,
                    "AsyncInitialize names no session without an asynchronous channel",
                ));
            };
            // IVI-6.1 puts the server's vendor id in this parameter; which half of it holds the
            // two characters was not found in the sources at hand: the lower half here.
            channel.send(
                MessageType::AsyncInitializeResponse,
                0,
                u32::from(u16::from_be_bytes(VENDOR_ID)),
                &[],
            )?;
            serve_async(&mut channel, id, &session, sessions)
        }
        _ => Err(channel.fatal(
            fatal::INVALID_INITIALIZATION,
            "the first message must be Initialize or AsyncInitialize",
        )),
    }
}

/// The synchronous channel: the instrument's messages.
fn serve_sync(
    channel: &mut Channel<'_>,
    id: u16,
    session: &Session,
    sessions: &Sessions,
    mut instrument: Box<dyn Instrument>,
) -> io::Result<()> {
    let mut last_id = crate::device::transport::hislip::message::ANY_MESSAGE_ID;
    let mut answer = Vec::new();
    loop {
        let message = match channel.next() {
            Ok(message) => message,
            Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e),
        };
        if let Some((header, payload)) = message {
            *session
                .progress
                .lock()
                .unwrap_or_else(PoisonError::into_inner) = Instant::now();
            match header.kind {
                MessageType::Data | MessageType::DataEnd => {
                    // IVI-6.1: a session's messages wait, unprocessed, while another session
                    // holds a lock it does not share; bounded here, then the session is closed.
                    if !wait_for_access(sessions, id, session) {
                        return Ok(());
                    }
                    last_id = header.parameter;
                    let mut data = payload;
                    // DataEND ends the message; the mock parses lines.
                    if header.kind == MessageType::DataEnd && data.last() != Some(&b'\n') {
                        data.push(b'\n');
                    }
                    if instrument.write_all(&data).is_err() {
                        return Ok(());
                    }
                }
                MessageType::Trigger => last_id = header.parameter,
                MessageType::DeviceClearComplete => {
                    drain(&mut instrument);
                    answer.clear();
                    last_id = crate::device::transport::hislip::message::ANY_MESSAGE_ID;
                    session.message_available.store(false, Ordering::Relaxed);
                    // No optional features (overlap, encryption): control code 0.
                    channel.send(MessageType::DeviceClearAcknowledge, 0, 0, &[])?;
                    continue;
                }
                MessageType::FatalError => return Ok(()),
                MessageType::Error => {}
                other => {
                    let text = format!(
                        "message type {} is not for the synchronous channel",
                        other.code()
                    );
                    channel.send(
                        MessageType::Error,
                        error::UNRECOGNIZED_MESSAGE_TYPE,
                        0,
                        text.as_bytes(),
                    )?;
                }
            }
        }
        // Whatever the instrument has answered goes out now: full pieces as Data while more
        // follows, the last as DataEND when it ends the answer's line (else as Data: an answer
        // cut short is not passed off as whole).
        let piece = (SERVER_MAX_MESSAGE as usize) - HEADER_LEN;
        loop {
            let hung_up = collect(&mut instrument, &mut answer, piece + 1);
            if answer.is_empty() {
                if hung_up {
                    return Ok(());
                }
                break;
            }
            session.message_available.store(true, Ordering::Relaxed);
            if answer.len() > piece {
                let rest = answer.split_off(piece);
                channel.send(MessageType::Data, 0, last_id, &answer)?;
                answer = rest;
                continue;
            }
            let kind = if answer.last() == Some(&b'\n') {
                MessageType::DataEnd
            } else {
                MessageType::Data
            };
            channel.send(kind, 0, last_id, &answer)?;
            answer.clear();
            session.message_available.store(false, Ordering::Relaxed);
            if hung_up {
                return Ok(());
            }
            break;
        }
    }
}

/// Append what the instrument has to `answer`, until it holds `limit` bytes or the instrument
/// has nothing more; `true` when the instrument hung up.
fn collect(instrument: &mut Box<dyn Instrument>, answer: &mut Vec<u8>, limit: usize) -> bool {
    let mut chunk = [0u8; 64 * 1024];
    while answer.len() < limit {
        let room = (limit - answer.len()).min(chunk.len());
        match instrument.read(&mut chunk[..room]) {
            Ok(0) => return true,
            Ok(n) => answer.extend_from_slice(&chunk[..n]),
            Err(_) => break,
        }
    }
    false
}

fn drain(instrument: &mut Box<dyn Instrument>) {
    let mut chunk = [0u8; 64 * 1024];
    for _ in 0..4096 {
        match instrument.read(&mut chunk) {
            Ok(n) if n > 0 => {}
            _ => break,
        }
    }
}

/// The asynchronous channel: device clear, locks, status, message size.
fn serve_async(
    channel: &mut Channel<'_>,
    id: u16,
    session: &Session,
    sessions: &Sessions,
) -> io::Result<()> {
    loop {
        if !session.alive.load(Ordering::Relaxed) {
            return Ok(());
        }
        // The session's work on its synchronous channel keeps this one from counting as idle.
        let progress = *session
            .progress
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        channel.deadlines.last_message = channel.deadlines.last_message.max(progress);
        channel.connection.note_progress_at(progress);
        let message = match channel.next() {
            Ok(message) => message,
            Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e),
        };
        let Some((header, payload)) = message else {
            continue;
        };
        match header.kind {
            MessageType::AsyncMaximumMessageSize => {
                if payload.len() != 8 {
                    channel.send(
                        MessageType::Error,
                        error::UNIDENTIFIED,
                        0,
                        b"AsyncMaximumMessageSize carries 8 bytes",
                    )?;
                    continue;
                }
                channel.send(
                    MessageType::AsyncMaximumMessageSizeResponse,
                    0,
                    0,
                    &SERVER_MAX_MESSAGE.to_be_bytes(),
                )?;
            }
            MessageType::AsyncDeviceClear => {
                channel.send(MessageType::AsyncDeviceClearAcknowledge, 0, 0, &[])?;
            }
            MessageType::AsyncLock => {
                let code = match header.control {
                    lock::REQUEST => {
                        let wait =
                            Duration::from_millis(u64::from(header.parameter)).min(MAX_LOCK_WAIT);
                        request_lock(sessions, id, &payload, wait)
                    }
                    lock::RELEASE => sessions.locks().release(id),
                    _ => {
                        channel.send(
                            MessageType::Error,
                            error::UNRECOGNIZED_CONTROL_CODE,
                            0,
                            b"AsyncLock control code",
                        )?;
                        continue;
                    }
                };
                channel.send(MessageType::AsyncLockResponse, code, 0, &[])?;
            }
            MessageType::AsyncLockInfo => {
                let (exclusive, holders) = sessions.locks().info();
                channel.send(
                    MessageType::AsyncLockInfoResponse,
                    u8::from(exclusive),
                    holders,
                    &[],
                )?;
            }
            MessageType::AsyncStatusQuery => {
                let mav = session.message_available.load(Ordering::Relaxed);
                channel.send(
                    MessageType::AsyncStatusResponse,
                    if mav { 0x10 } else { 0 },
                    0,
                    &[],
                )?;
            }
            MessageType::AsyncRemoteLocalControl => {
                channel.send(MessageType::AsyncRemoteLocalResponse, 0, 0, &[])?;
            }
            MessageType::FatalError => return Ok(()),
            MessageType::Error => {}
            other => {
                let text = format!(
                    "message type {} is not for the asynchronous channel",
                    other.code()
                );
                channel.send(
                    MessageType::Error,
                    error::UNRECOGNIZED_MESSAGE_TYPE,
                    0,
                    text.as_bytes(),
                )?;
            }
        }
    }
}

/// Wait until `id` may reach the instrument (it holds a lock, or no other session holds one
/// it is kept out by), at most [`MAX_LOCKED_OUT`]; false when the wait ran out or the session
/// ended.
fn wait_for_access(sessions: &Sessions, id: u16, session: &Session) -> bool {
    let deadline = Instant::now() + MAX_LOCKED_OUT;
    loop {
        if sessions.locks().grants_access(id) {
            return true;
        }
        if !session.alive.load(Ordering::Relaxed) || Instant::now() >= deadline {
            return false;
        }
        thread::sleep(POLL);
    }
}

fn request_lock(sessions: &Sessions, id: u16, lock_string: &[u8], wait: Duration) -> u8 {
    let deadline = Instant::now() + wait;
    loop {
        if let Some(code) = sessions.locks().try_request(id, lock_string) {
            return code;
        }
        if Instant::now() >= deadline {
            return lock::FAILURE;
        }
        thread::sleep(POLL);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_locks_agree_on_their_string_and_keep_the_exclusive_one_out() {
        let mut t = LockTable::default();
        assert!(
            t.grants_access(1) && t.grants_access(3),
            "no lock: all may talk"
        );
        assert_eq!(t.try_request(1, b"rig"), Some(lock::SUCCESS));
        assert_eq!(t.try_request(2, b"rig"), Some(lock::SUCCESS));
        assert!(t.grants_access(1) && t.grants_access(2) && !t.grants_access(3));
        assert_eq!(t.try_request(3, b"other"), None, "another string waits");
        assert_eq!(
            t.try_request(3, b""),
            None,
            "exclusive waits for the sharers"
        );
        assert_eq!(t.info(), (false, 2));
        assert_eq!(t.release(1), lock::SUCCESS_SHARED);
        assert_eq!(t.release(1), lock::ERROR, "1 holds nothing now");
        assert_eq!(t.release(2), lock::SUCCESS_SHARED);
        // Nobody shares now: another string, then the exclusive lock, may be had.
        assert_eq!(t.try_request(3, b"other"), Some(lock::SUCCESS));
        assert_eq!(t.release(3), lock::SUCCESS_SHARED);
        assert_eq!(t.try_request(4, b""), Some(lock::SUCCESS));
        assert!(t.grants_access(4) && !t.grants_access(3));
        assert_eq!(
            t.try_request(5, b"rig"),
            None,
            "sharing waits for the exclusive holder"
        );
        assert_eq!(t.info(), (true, 1));
        // The exclusive holder may share as well; its release lets go of the exclusive first.
        assert_eq!(t.try_request(4, b"rig"), Some(lock::SUCCESS));
        assert_eq!(t.info(), (true, 1));
        assert_eq!(t.release(4), lock::SUCCESS);
        assert_eq!(t.release(4), lock::SUCCESS_SHARED);
        assert_eq!(t.try_request(6, &[b'k'; 257]), Some(lock::ERROR));
        t.try_request(7, b"rig");
        t.release_all(7);
        assert_eq!(t, LockTable::default());
    }
}
