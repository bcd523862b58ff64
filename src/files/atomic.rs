//! The one writer of output files: whatever a command writes (a render, a measurement, a report,
//! a capture's shots and manifest, a port file) appears under its name whole or not at all.
//!
//! The bytes go to a temporary file in the target's folder whose name has random characters and
//! which is created exclusively (`O_CREAT | O_EXCL`: a symbolic link planted at the name makes
//! the creation fail and another name is tried, so it is never followed), then synced, renamed
//! over the target and the folder synced. Two writers to one target each rename a whole file of
//! their own; the last rename wins. A write that fails removes its temporary file and leaves the
//! old target as it was; an interrupt removes every temporary file still open
//! ([`remove_unfinished_and_exit`]).

use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};
use tempfile::NamedTempFile;

/// How every temporary file's name ends: `.NAME.XXXXXX.tprf-partial`, so that a reader of a
/// folder (`replay`) can tell one left behind by a process killed outright.
pub const TEMPORARY_SUFFIX: &str = ".tprf-partial";

/// Temporary files not yet renamed into place, for the interrupt handler to remove. Creating,
/// renaming and removing one hold the lock, so a handler that holds it while the process exits
/// never misses a file created a moment before.
static UNFINISHED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn unfinished() -> MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the lock leaves the list as valid as before it.
    UNFINISHED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A file system error while writing `path`, saying what was being done.
#[derive(Debug, thiserror::Error)]
#[error("{}: {action}: {source}", path.display())]
pub struct WriteError {
    pub path: PathBuf,
    pub action: &'static str,
    #[source]
    pub source: io::Error,
}

/// An output being written: [`Write`] into it, then [`commit`](AtomicFile::commit). Dropped
/// without a commit (an error, a panic), it removes its temporary file and the target is
/// untouched.
pub struct AtomicFile {
    target: PathBuf,
    temporary: PathBuf,
    file: Option<BufWriter<NamedTempFile>>,
}

impl AtomicFile {
    /// Start writing `target`: creates the temporary file beside it at once, so that a folder
    /// that cannot be written fails before any long work.
    pub fn create(target: &Path) -> Result<Self, WriteError> {
        check_target(target)?;
        let folder = folder_of(target);
        let mut prefix = std::ffi::OsString::from(".");
        prefix.push(target.file_name().unwrap_or_default());
        prefix.push(".");
        let mut list = unfinished();
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(TEMPORARY_SUFFIX);
        // What File::create gives (0666 less the umask), not tempfile's private 0600: an output
        // is shared as any file the user writes.
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let file = builder.tempfile_in(folder).map_err(|source| WriteError {
            path: target.to_path_buf(),
            action: "cannot create a temporary file beside it",
            source,
        })?;
        let temporary = file.path().to_path_buf();
        list.push(temporary.clone());
        drop(list);
        Ok(AtomicFile {
            target: target.to_path_buf(),
            temporary,
            file: Some(BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// The name the file will have.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Sync the bytes, rename them over the target and sync the folder.
    pub fn commit(mut self) -> Result<(), WriteError> {
        let error = |action, source| WriteError {
            path: self.target.clone(),
            action,
            source,
        };
        let writer = self
            .file
            .take()
            .expect("an uncommitted file has its writer");
        let file = writer
            .into_inner()
            .map_err(|e| error("writing", e.into_error()))?;
        file.as_file().sync_all().map_err(|e| error("writing", e))?;
        let mut list = unfinished();
        let persisted = file.persist(&self.target);
        list.retain(|p| *p != self.temporary);
        drop(list);
        // On failure the temporary file comes back in the error and is removed as it drops.
        persisted.map_err(|e| error("cannot move the finished file into place", e.error))?;
        // The rename is durable only once the folder is synced (where folders can be opened).
        if let Ok(folder) = std::fs::File::open(folder_of(&self.target)) {
            let _ = folder.sync_all();
        }
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file
            .as_mut()
            .expect("an uncommitted file has its writer")
            .write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file
            .as_mut()
            .expect("an uncommitted file has its writer")
            .flush()
    }
}

/// For writers that go back to fill in sizes (the `.npz` zip).
impl Seek for AtomicFile {
    fn seek(&mut self, position: SeekFrom) -> io::Result<u64> {
        self.file
            .as_mut()
            .expect("an uncommitted file has its writer")
            .seek(position)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(writer) = self.file.take() {
            let mut list = unfinished();
            // Dropping the temporary file removes it; what is still buffered is not wanted.
            let (file, _) = writer.into_parts();
            drop(file);
            list.retain(|p| *p != self.temporary);
        }
    }
}

/// Refuse a `target` that exists and is not a regular file (or a link to one): a FIFO, a
/// device, a socket or a folder. Opening one to write would block (a FIFO with no reader) or
/// write somewhere else than a file, and the rename would silently replace it; so it fails at
/// once, before any long work, with what it is.
pub fn check_target(target: &Path) -> Result<(), WriteError> {
    let Ok(metadata) = std::fs::metadata(target) else {
        // Absent (or a dangling link, which the rename replaces): a new file.
        return Ok(());
    };
    if metadata.is_file() {
        return Ok(());
    }
    let links = super::input::link_target(target)
        .map(|t| format!(" (it links to {})", t.display()))
        .unwrap_or_default();
    Err(WriteError {
        path: target.to_path_buf(),
        action: "cannot be written",
        source: io::Error::other(format!(
            "it is {}{links}, not a regular file: an output is written beside it and renamed over it, which would replace it; give the name of a regular file",
            super::input::kind_of(&metadata)
        )),
    })
}

/// Write `bytes` to `target` atomically.
pub fn write_atomically(target: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let mut file = AtomicFile::create(target)?;
    file.write_all(bytes).map_err(|source| WriteError {
        path: target.to_path_buf(),
        action: "writing",
        source,
    })?;
    file.commit()
}

/// For an interrupt handler: remove every temporary file not yet renamed into place and end the
/// process with `code`, holding the list so that no writer starts or finishes meanwhile.
pub fn remove_unfinished_and_exit(code: i32) -> ! {
    let list = unfinished();
    for file in list.iter() {
        let _ = std::fs::remove_file(file);
    }
    std::process::exit(code)
}

/// Whether a file name is one of [`AtomicFile`]'s temporary names, or the fixed names earlier
/// versions used (`.NAME.partial-PID`, `NAME.partial`): what a killed writer leaves behind.
pub fn is_temporary_name(name: &str) -> bool {
    name.ends_with(TEMPORARY_SUFFIX)
        || name.ends_with(".partial")
        || (name.starts_with('.') && name.contains(".partial-"))
}

fn folder_of(target: &Path) -> &Path {
    match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names_in(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_writer_that_fails_midway_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        std::fs::write(&target, b"old\n").unwrap();
        let mut file = AtomicFile::create(&target).unwrap();
        file.write_all(&[b'x'; 100_000]).unwrap();
        assert_eq!(names_in(dir.path()).len(), 2, "the temporary file is there");
        // The caller's own writing fails (a serialiser error, say): the file is dropped.
        drop(file);
        assert_eq!(names_in(dir.path()), ["out.csv"]);
        assert_eq!(std::fs::read(&target).unwrap(), b"old\n");
    }

    #[test]
    fn the_new_file_replaces_the_old_one_and_its_mode_follows_the_umask() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.json");
        std::fs::write(&target, b"old").unwrap();
        write_atomically(&target, b"new").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        assert_eq!(names_in(dir.path()), ["out.json"]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&target).unwrap().permissions().mode() & 0o777;
            // Never tempfile's private 0600 unless the umask says so: group or others may read.
            let reference = dir.path().join("reference");
            std::fs::File::create(&reference).unwrap();
            let expected = std::fs::metadata(&reference).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, expected);
        }
    }

    #[test]
    fn temporary_names_are_told_apart_from_data_files() {
        assert!(is_temporary_name(".waveform-0001.csv.a1B2c3.tprf-partial"));
        assert!(is_temporary_name(".capture.json.partial-4242"));
        assert!(is_temporary_name("out.csv.partial"));
        assert!(!is_temporary_name("waveform-0001.csv"));
        assert!(!is_temporary_name("capture.json"));
    }
}
