//! A mock scope on a TCP port, as a raw SCPI socket (what port 5025 speaks): one simulated scope
//! per connection, a bounded number of connections, and every byte the client sends handled by
//! the bounded [`MockScope`]. The accept loop and its eviction are shared with the VXI-11 and
//! HiSLIP servers ([`super::vxi11_server`], [`super::hislip_server`]).
//!
//! No client can hold a slot it does not use: a command line begun must end within
//! [`ServerLimits::line_deadline`] (a client sending a byte at a time is closed), a silent
//! connection is closed after [`ServerLimits::idle_timeout`], a reply that makes no progress for
//! [`ServerLimits::write_timeout`] (a client that never reads) drops the client, and when every
//! slot is taken the connection stalled longest (silent, stuck in a partial line, or not reading
//! its replies) for at least [`ServerLimits::evict_stalled_after`] is closed to serve the new one.

use super::MockScope;
use std::io::{self, IoSlice, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy)]
pub struct ServerLimits {
    /// Connections served at once; when all are taken, a stalled one makes room or the new
    /// connection is closed at once with a message on stderr.
    pub max_connections: usize,
    /// A connection silent for this long is closed.
    pub idle_timeout: Duration,
    /// A command line begun (bytes after the last newline) must be finished within this long.
    pub line_deadline: Duration,
    /// A reply that makes no progress for this long (the client does not read) drops the client.
    pub write_timeout: Duration,
    /// When every slot is taken, a connection stalled this long may be closed for a new one.
    pub evict_stalled_after: Duration,
}

impl Default for ServerLimits {
    fn default() -> Self {
        ServerLimits {
            max_connections: 8,
            idle_timeout: Duration::from_secs(300),
            line_deadline: Duration::from_secs(5),
            write_timeout: Duration::from_secs(10),
            evict_stalled_after: Duration::from_secs(1),
        }
    }
}

/// How often a connection waiting for bytes looks at its deadlines.
pub(crate) const TICK: Duration = Duration::from_millis(200);

/// What the accept loop knows of a connection being served (here, and by the VXI-11 and HiSLIP
/// servers, which share the loop and its eviction).
pub(crate) struct Connection {
    id: u64,
    peer: SocketAddr,
    /// A second handle on the socket, to close it from the accept loop.
    socket: TcpStream,
    activity: Mutex<Activity>,
}

#[derive(Clone, Copy)]
struct Activity {
    /// The last byte read or written.
    progress: Instant,
    /// When the unfinished command line began, if one is pending.
    partial_since: Option<Instant>,
    /// A reply is being written.
    writing: bool,
}

impl Connection {
    fn activity(&self) -> std::sync::MutexGuard<'_, Activity> {
        self.activity.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Since when the connection has done nothing useful: its partial line's start, else its
    /// last byte in or out (also while a reply it does not read is stuck).
    fn stalled_since(&self) -> Instant {
        let a = *self.activity();
        a.partial_since.unwrap_or(a.progress).min(a.progress)
    }

    pub(crate) fn note_progress(&self) {
        self.activity().progress = Instant::now();
    }

    /// Progress made elsewhere on this connection's behalf (a HiSLIP asynchronous channel
    /// lives while its session's synchronous channel works).
    pub(crate) fn note_progress_at(&self, at: Instant) {
        let mut a = self.activity();
        a.progress = a.progress.max(at);
    }

    /// Since when a message begun is unfinished (`None`: none is).
    pub(crate) fn set_partial_since(&self, since: Option<Instant>) {
        self.activity().partial_since = since;
    }

    pub(crate) fn set_writing(&self, writing: bool) {
        self.activity().writing = writing;
    }
}

/// Something a mock server drives as its instrument: a [`MockScope`], or one behind the fault
/// catalogue's wrapper in tests.
pub trait Instrument: Read + Write + Send {}
impl<T: Read + Write + Send> Instrument for T {}

/// A fresh instrument for each connection (or VXI-11 link, or HiSLIP session).
pub type InstrumentFactory = Arc<dyn Fn() -> Box<dyn Instrument> + Send + Sync>;

/// Accept connections on `listener` until `stop` is set, each served by a fresh scope from
/// `make_scope` on its own thread. Returns when `stop` is seen (checked between accepts).
pub fn serve(
    listener: TcpListener,
    make_scope: Arc<dyn Fn() -> MockScope + Send + Sync>,
    limits: ServerLimits,
    stop: Arc<AtomicBool>,
) -> io::Result<()> {
    accept_loop(
        listener,
        limits,
        stop,
        Arc::new(move |stream, connection: Arc<Connection>| {
            serve_connection(stream, make_scope(), limits, &connection)
        }),
    )
}

/// How a server serves one accepted connection.
pub(crate) type Handler = Arc<dyn Fn(TcpStream, Arc<Connection>) -> io::Result<()> + Send + Sync>;

/// The accept loop every mock server shares: at most `limits.max_connections` served at once,
/// each on its own thread through `handler`; when every slot is taken, the one stalled longest
/// makes room (see the module documentation).
pub(crate) fn accept_loop(
    listener: TcpListener,
    limits: ServerLimits,
    stop: Arc<AtomicBool>,
    handler: Handler,
) -> io::Result<()> {
    let served: Arc<Mutex<Vec<Arc<Connection>>>> = Arc::new(Mutex::new(Vec::new()));
    let next_id = AtomicU64::new(0);
    listener.set_nonblocking(true)?;
    while !stop.load(Ordering::Relaxed) {
        let (stream, peer) = match listener.accept() {
            Ok(pair) => pair,
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => {
                // A client that vanished mid-handshake is its problem, not the server's.
                eprintln!("mock-scope: accept failed: {e}");
                continue;
            }
        };
        let mut slots = served.lock().unwrap_or_else(PoisonError::into_inner);
        if slots.len() >= limits.max_connections && !make_room(&mut slots, peer, &limits) {
            eprintln!(
                "mock-scope: refusing {peer}: already serving {} connections, none stalled",
                limits.max_connections
            );
            drop(stream);
            continue;
        }
        let Ok(socket) = stream.try_clone() else {
            continue;
        };
        let now = Instant::now();
        let connection = Arc::new(Connection {
            id: next_id.fetch_add(1, Ordering::Relaxed),
            peer,
            socket,
            activity: Mutex::new(Activity {
                progress: now,
                partial_since: None,
                writing: false,
            }),
        });
        slots.push(connection.clone());
        drop(slots);
        let served = served.clone();
        let handler = handler.clone();
        std::thread::spawn(move || {
            if let Err(e) = handler(stream, connection.clone()) {
                eprintln!("mock-scope: connection from {peer} ended: {e}");
            }
            served
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .retain(|c| c.id != connection.id);
        });
    }
    Ok(())
}

/// Close the connection stalled longest, if stalled long enough, to serve `peer`.
fn make_room(slots: &mut Vec<Arc<Connection>>, peer: SocketAddr, limits: &ServerLimits) -> bool {
    let now = Instant::now();
    let Some((index, stalled)) = slots
        .iter()
        .enumerate()
        .map(|(i, c)| (i, now.saturating_duration_since(c.stalled_since())))
        .filter(|(_, stalled)| *stalled >= limits.evict_stalled_after)
        .max_by_key(|(_, stalled)| *stalled)
    else {
        return false;
    };
    let evicted = slots.swap_remove(index);
    let writing = evicted.activity().writing;
    eprintln!(
        "mock-scope: closing {} ({} for {:.1} s) to serve {peer}: every slot was taken",
        evicted.peer,
        if writing {
            "not reading its replies"
        } else {
            "stalled"
        },
        stalled.as_secs_f64()
    );
    let _ = evicted.socket.shutdown(Shutdown::Both);
    true
}

/// Serve one client: bytes in go to the scope, its replies go out as soon as they exist.
pub fn serve_one(stream: TcpStream, scope: MockScope, limits: ServerLimits) -> io::Result<()> {
    let now = Instant::now();
    let connection = Connection {
        id: 0,
        peer: stream.peer_addr()?,
        socket: stream.try_clone()?,
        activity: Mutex::new(Activity {
            progress: now,
            partial_since: None,
            writing: false,
        }),
    };
    serve_connection(stream, scope, limits, &connection)
}

fn serve_connection(
    mut stream: TcpStream,
    mut scope: MockScope,
    limits: ServerLimits,
    connection: &Connection,
) -> io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(TICK))?;
    stream.set_write_timeout(Some(limits.write_timeout))?;
    stream.set_nodelay(true)?;
    let mut incoming = vec![0u8; 64 * 1024];
    let mut last_read = Instant::now();
    loop {
        match stream.read(&mut incoming) {
            Ok(0) => return Ok(()),
            Ok(n) => {
                let now = Instant::now();
                last_read = now;
                let chunk = &incoming[..n];
                {
                    let mut a = connection.activity();
                    a.progress = now;
                    a.partial_since = match chunk.iter().rposition(|&b| b == b'\n') {
                        Some(end) if end + 1 == n => None,
                        // A line ended here and another began after it.
                        Some(_) => Some(now),
                        None => Some(a.partial_since.unwrap_or(now)),
                    };
                }
                scope.write_all(chunk)?;
                connection.activity().writing = true;
                // Straight from the scope's queue to the socket: no copy of a record here.
                let written = scope.write_replies_to(&mut Progress {
                    stream: &mut stream,
                    connection,
                });
                connection.activity().writing = false;
                written.map_err(|e| match e.kind() {
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut => io::Error::new(
                        io::ErrorKind::TimedOut,
                        format!(
                            "the client read nothing of its reply for {} s",
                            limits.write_timeout.as_secs_f64()
                        ),
                    ),
                    _ => e,
                })?;
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) => {}
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        }
        let partial_since = connection.activity().partial_since;
        if let Some(since) = partial_since
            && since.elapsed() > limits.line_deadline
        {
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                format!(
                    "a command line left unfinished for {} s",
                    limits.line_deadline.as_secs_f64()
                ),
            ));
        }
        if last_read.elapsed() > limits.idle_timeout {
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                format!("silent for {} s", limits.idle_timeout.as_secs_f64()),
            ));
        }
    }
}

/// The deadlines of a framed connection (VXI-11 records, HiSLIP messages) between two reads:
/// a message begun must be finished within `line_deadline` and a connection silent for
/// `idle_timeout` (since `last_message`) is closed, as for the raw socket's lines.
pub(crate) struct FramedDeadlines {
    partial_since: Option<Instant>,
    pub(crate) last_message: Instant,
}

impl FramedDeadlines {
    pub(crate) fn new() -> Self {
        FramedDeadlines {
            partial_since: None,
            last_message: Instant::now(),
        }
    }

    /// A whole message arrived.
    pub(crate) fn message(&mut self, connection: &Connection) {
        self.partial_since = None;
        self.last_message = Instant::now();
        connection.set_partial_since(None);
        connection.note_progress();
    }

    /// After a read that gave no whole message: `partial` says whether part of one is held.
    pub(crate) fn check(
        &mut self,
        partial: bool,
        limits: &ServerLimits,
        connection: &Connection,
    ) -> io::Result<()> {
        let now = Instant::now();
        if partial {
            let since = *self.partial_since.get_or_insert(now);
            connection.set_partial_since(Some(since));
            if now.duration_since(since) > limits.line_deadline {
                return Err(io::Error::new(
                    io::ErrorKind::TimedOut,
                    format!(
                        "a message left unfinished for {} s",
                        limits.line_deadline.as_secs_f64()
                    ),
                ));
            }
        }
        if now.duration_since(self.last_message) > limits.idle_timeout {
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                format!("silent for {} s", limits.idle_timeout.as_secs_f64()),
            ));
        }
        Ok(())
    }
}

/// Whether an error is a read timeout (a tick without bytes), not a failure.
pub(crate) fn is_tick(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
    )
}

/// The socket, noting every byte written as progress (a reply read slowly is not a stall).
struct Progress<'a> {
    stream: &'a mut TcpStream,
    connection: &'a Connection,
}

impl Write for Progress<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.stream.write(buf)?;
        self.connection.note_progress();
        Ok(n)
    }

    fn write_vectored(&mut self, bufs: &[IoSlice<'_>]) -> io::Result<usize> {
        let n = self.stream.write_vectored(bufs)?;
        self.connection.note_progress();
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.stream.flush()
    }
}
