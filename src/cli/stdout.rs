//! Standard output for the subcommands, marked so that a reader closing it early
//! (`tprf ... | head`) is told apart from every other broken pipe, such as an instrument's
//! socket, which is a device fault and must be reported.

use std::io::{self, Write};

/// Why a write to standard output failed: its reader went away.
#[derive(Debug)]
pub struct StdoutClosed;

impl std::fmt::Display for StdoutClosed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("standard output was closed by its reader")
    }
}

impl std::error::Error for StdoutClosed {}

/// A writer whose broken-pipe errors say they came from standard output.
pub struct Marked<W>(W);

/// Standard output, locked, with its broken pipes marked.
pub fn stdout() -> Marked<io::StdoutLock<'static>> {
    Marked(io::stdout().lock())
}

fn mark(e: io::Error) -> io::Error {
    if e.kind() == io::ErrorKind::BrokenPipe {
        io::Error::new(io::ErrorKind::BrokenPipe, StdoutClosed)
    } else {
        e
    }
}

impl<W: Write> Write for Marked<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.write(buf).map_err(mark)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.0.flush().map_err(mark)
    }
}

/// Whether `err` is standard output closed by its reader (then `tprf` exits with success);
/// any other broken pipe in the chain is not.
pub fn is_stdout_closed(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.is::<StdoutClosed>()
            || e.downcast_ref::<io::Error>()
                .and_then(|io| io.get_ref())
                .is_some_and(|inner| inner.is::<StdoutClosed>())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    /// A reader that has gone away.
    struct Closed;
    impl Write for Closed {
        fn write(&mut self, _: &[u8]) -> io::Result<usize> {
            Err(io::ErrorKind::BrokenPipe.into())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    fn print_to(out: &mut impl Write) -> anyhow::Result<()> {
        writeln!(out, "a line")?;
        Ok(())
    }

    #[test]
    fn only_a_broken_pipe_on_stdout_counts_as_stdout_closed() {
        let err = print_to(&mut Marked(Closed)).unwrap_err();
        assert!(is_stdout_closed(&err), "{err:#}");
        // With context on top, still standard output.
        let err = print_to(&mut Marked(Closed))
            .context("printing the summary")
            .unwrap_err();
        assert!(is_stdout_closed(&err), "{err:#}");
        // An instrument's socket closing is a device fault, wherever it sits in the chain.
        let device: anyhow::Result<()> = Err(io::Error::new(
            io::ErrorKind::BrokenPipe,
            "TCPIP0::10.0.0.2::5025::SOCKET: the instrument dropped the connection",
        ))
        .context("shot 3");
        let err = device.unwrap_err();
        assert!(!is_stdout_closed(&err), "{err:#}");
        // Unmarked output (a file) with a broken pipe is not standard output either.
        let err = print_to(&mut Closed).unwrap_err();
        assert!(!is_stdout_closed(&err));
    }
}
