//! Ctrl-C (SIGINT), SIGTERM and SIGHUP for every command: one handler for the process. By
//! default it removes every temporary file of an output not yet renamed into place
//! ([`tprf::files::remove_unfinished_and_exit`]) and exits with code 130 at once, keeping
//! everything a command has already written whole (a convergence table's finished rows, a
//! capture's shots). A command that stops cleanly by itself (`capture`, between shots) polls
//! instead, and records which signal stopped it ([`signal_name`]).
//!
//! ctrlc handles SIGINT; SIGTERM and SIGHUP get a small handler of our own that notes which
//! signal came and passes it on as SIGINT, so one handler runs for all three and still knows
//! what happened (ctrlc's own termination handling does not say which signal it caught).

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static POLLED: AtomicBool = AtomicBool::new(false);
/// The termination signal passed on as SIGINT, or 0 for a real SIGINT.
static FORWARDED: AtomicI32 = AtomicI32::new(0);

/// Install the handlers; call once, before any command runs.
pub fn install() {
    // If a handler cannot be installed (it never fails on Unix or Windows in one process), Ctrl-C
    // keeps the system's default: the process ends with the signal.
    let _ = ctrlc::set_handler(on_interrupt);
    #[cfg(unix)]
    forward_termination_signals();
}

#[cfg(unix)]
fn forward_termination_signals() {
    extern "C" fn forward(signal: libc::c_int) {
        // Only async-signal-safe work here: an atomic store and raise(3).
        FORWARDED.store(signal, Ordering::SeqCst);
        unsafe {
            libc::raise(libc::SIGINT);
        }
    }
    for signal in [libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: `forward` is async-signal-safe, and installing a handler has no other effect.
        unsafe {
            libc::signal(
                signal,
                forward as extern "C" fn(libc::c_int) as libc::sighandler_t,
            );
        }
    }
}

/// The signal that interrupted the command, as a user would name it.
pub fn signal_name() -> &'static str {
    #[cfg(unix)]
    match FORWARDED.load(Ordering::SeqCst) {
        libc::SIGTERM => return "SIGTERM",
        libc::SIGHUP => return "SIGHUP",
        _ => {}
    }
    "Ctrl-C"
}

fn on_interrupt() {
    REQUESTED.store(true, Ordering::SeqCst);
    if POLLED.load(Ordering::SeqCst) {
        return;
    }
    eprintln!("\ninterrupted by {}", signal_name());
    tprf::files::remove_unfinished_and_exit(i32::from(super::exit::Failure::Interrupted.code()));
}

/// From now on Ctrl-C only sets the flag [`requested`] reads: the command stops by itself.
pub fn poll_instead() {
    POLLED.store(true, Ordering::SeqCst);
}

/// Whether Ctrl-C (or SIGTERM, SIGHUP) has come.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}
