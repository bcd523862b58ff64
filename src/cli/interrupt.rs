//! Ctrl-C (SIGINT) for every command: one handler for the process. By default it removes the
//! unfinished files a command registered and exits with code 130 at once, keeping everything a
//! command has already written whole (a convergence table's finished rows, a capture's shots).
//! A command that stops cleanly by itself (`capture`, between shots) polls instead.

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static POLLED: AtomicBool = AtomicBool::new(false);
/// Files that are not whole until the command renames them into place.
static UNFINISHED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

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
    if let Ok(files) = UNFINISHED.lock() {
        for file in files.iter() {
            let _ = std::fs::remove_file(file);
        }
    }
    eprintln!("\ninterrupted (Ctrl-C)");
    std::process::exit(i32::from(super::exit::Failure::Interrupted.code()));
}

/// From now on Ctrl-C only sets the flag [`requested`] reads: the command stops by itself.
pub fn poll_instead() {
    POLLED.store(true, Ordering::SeqCst);
}

/// Whether Ctrl-C has been pressed.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Remove `file` if the command is interrupted before [`finished`] is called for it.
pub fn unfinished(file: PathBuf) {
    if let Ok(mut files) = UNFINISHED.lock() {
        files.push(file);
    }
}

/// `file` is whole (or gone): an interrupt no longer removes it.
pub fn finished(file: &std::path::Path) {
    if let Ok(mut files) = UNFINISHED.lock() {
        files.retain(|f| f != file);
    }
}
