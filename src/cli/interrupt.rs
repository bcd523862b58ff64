//! Ctrl-C (SIGINT), SIGTERM and SIGHUP for every command: one handler for the process. By
//! default it removes every temporary file of an output not yet renamed into place
//! ([`tprf::files::remove_unfinished_and_exit`]) and exits with code 130 at once, keeping
//! everything a command has already written whole (a convergence table's finished rows, a
//! capture's shots). A command that stops cleanly by itself (`capture`, between shots) polls
//! instead.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static POLLED: AtomicBool = AtomicBool::new(false);

/// Install the handler; call once, before any command runs.
pub fn install() {
    // If a handler cannot be installed (it never fails on Unix or Windows in one process), Ctrl-C
    // keeps the system's default: the process ends with the signal.
    let _ = ctrlc::set_handler(on_interrupt);
}

fn on_interrupt() {
    REQUESTED.store(true, Ordering::SeqCst);
    if POLLED.load(Ordering::SeqCst) {
        return;
    }
    eprintln!("\ninterrupted (Ctrl-C or a termination signal)");
    tprf::files::remove_unfinished_and_exit(i32::from(super::exit::Failure::Interrupted.code()));
}

/// From now on Ctrl-C only sets the flag [`requested`] reads: the command stops by itself.
pub fn poll_instead() {
    POLLED.store(true, Ordering::SeqCst);
}

/// Whether Ctrl-C has been pressed.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}
