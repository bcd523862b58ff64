//! A mock scope on a TCP port, as a raw SCPI socket (what port 5025 speaks): one simulated scope
//! per connection, a bounded number of connections, an idle timeout, and every byte the client
//! sends handled by the bounded [`MockScope`].

use super::MockScope;
use std::io::{self, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

#[derive(Debug, Clone, Copy)]
pub struct ServerLimits {
    /// Connections served at once; more are closed at once with a message on stderr.
    pub max_connections: usize,
    /// A connection silent for this long is closed.
    pub idle_timeout: Duration,
    /// A client that does not read its replies for this long is dropped.
    pub write_timeout: Duration,
}

impl Default for ServerLimits {
    fn default() -> Self {
        ServerLimits {
            max_connections: 8,
            idle_timeout: Duration::from_secs(300),
            write_timeout: Duration::from_secs(30),
        }
    }
}

/// Accept connections on `listener` until `stop` is set, each served by a fresh scope from
/// `make_scope` on its own thread. Returns when `stop` is seen (checked between accepts).
pub fn serve(
    listener: TcpListener,
    make_scope: Arc<dyn Fn() -> MockScope + Send + Sync>,
    limits: ServerLimits,
    stop: Arc<AtomicBool>,
) -> io::Result<()> {
    let active = Arc::new(AtomicUsize::new(0));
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
        if active.load(Ordering::SeqCst) >= limits.max_connections {
            eprintln!(
                "mock-scope: refusing {peer}: already serving {} connections",
                limits.max_connections
            );
            drop(stream);
            continue;
        }
        active.fetch_add(1, Ordering::SeqCst);
        let active = active.clone();
        let scope = make_scope();
        std::thread::spawn(move || {
            if let Err(e) = serve_one(stream, scope, limits) {
                eprintln!("mock-scope: connection from {peer} ended: {e}");
            }
            active.fetch_sub(1, Ordering::SeqCst);
        });
    }
    Ok(())
}

/// Serve one client: bytes in go to the scope, its replies go out as soon as they exist.
pub fn serve_one(
    mut stream: TcpStream,
    mut scope: MockScope,
    limits: ServerLimits,
) -> io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(limits.idle_timeout))?;
    stream.set_write_timeout(Some(limits.write_timeout))?;
    stream.set_nodelay(true)?;
    let mut incoming = vec![0u8; 64 * 1024];
    loop {
        let n = match stream.read(&mut incoming) {
            Ok(0) => return Ok(()),
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        scope.write_all(&incoming[..n])?;
        // Straight from the scope's queue to the socket: no copy of a record into a buffer here.
        scope.write_replies_to(&mut stream)?;
    }
}
