//! The one way an input file is opened (scenes, meshes, sensor files, rendered TPRFs, capture
//! files, imported sources): only a regular file is read, and never more than a limit.
//!
//! The file is opened without blocking (a FIFO with no writer would otherwise hang `open`
//! forever) and what was opened is checked, not the name beforehand, so nothing can be swapped
//! in between. FIFOs, devices (a link to `/dev/zero` would be read until memory runs out),
//! sockets and folders are refused with what they are. A capture's data files are also refused
//! when they are symbolic links ([`open_input`] with `follow_links` false): a bundle is its own
//! folder's files.

use std::fs::{File, Metadata};
use std::io::{self, Read};
use std::path::{Path, PathBuf};

/// Why an input could not be read.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("{}: cannot read the {what}: {source}", path.display())]
    Read {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: io::Error,
    },
    #[error("{}: the {what} is {kind}, not a regular file{}", path.display(), links_to(target))]
    NotRegular {
        path: PathBuf,
        what: &'static str,
        kind: &'static str,
        /// Where a symbolic link led, when the path is one.
        target: Option<PathBuf>,
    },
    #[error("{}: the {what} is a symbolic link{}; its data must be a file in its own folder", path.display(), links_to(target))]
    Link {
        path: PathBuf,
        what: &'static str,
        target: Option<PathBuf>,
    },
    #[error("{}: the {what} is larger than {max_bytes} bytes", path.display())]
    Oversized {
        path: PathBuf,
        what: &'static str,
        max_bytes: u64,
    },
}

impl InputError {
    /// The path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            InputError::Read { path, .. }
            | InputError::NotRegular { path, .. }
            | InputError::Link { path, .. }
            | InputError::Oversized { path, .. } => path,
        }
    }

    /// The message without its leading `PATH: `, for callers that name the file themselves.
    pub fn problem(&self) -> String {
        let text = self.to_string();
        let prefix = format!("{}: ", self.path().display());
        text.strip_prefix(&prefix)
            .map(str::to_string)
            .unwrap_or(text)
    }
}

fn links_to(target: &Option<PathBuf>) -> String {
    target
        .as_ref()
        .map(|t| format!(" (it links to {})", t.display()))
        .unwrap_or_default()
}

/// An input opened and checked to be a regular file, with its metadata (its size bounds what is
/// read from it).
pub struct Opened {
    pub file: File,
    pub metadata: Metadata,
}

/// Open `path` (called a `what` in errors, e.g. "mesh file") for reading if it is a regular
/// file. With `follow_links` false a symbolic link is refused, not followed.
pub fn open_input(
    path: &Path,
    what: &'static str,
    follow_links: bool,
) -> Result<Opened, InputError> {
    let read_error = |source| InputError::Read {
        path: path.to_path_buf(),
        what,
        source,
    };
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        let mut flags = libc::O_NONBLOCK | libc::O_NOCTTY;
        if !follow_links {
            flags |= libc::O_NOFOLLOW;
        }
        options.custom_flags(flags);
    }
    let file = match options.open(path) {
        Ok(file) => file,
        // A socket cannot be opened at all, a link refused by O_NOFOLLOW fails with ELOOP: say
        // what the path is rather than the bare system error.
        Err(e) => return Err(describe(path, what, follow_links).unwrap_or_else(|| read_error(e))),
    };
    #[cfg(not(unix))]
    if !follow_links && std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(link_error(path, what));
    }
    let metadata = file.metadata().map_err(read_error)?;
    if !metadata.is_file() {
        return Err(InputError::NotRegular {
            path: path.to_path_buf(),
            what,
            kind: kind_of(&metadata),
            target: link_target(path),
        });
    }
    Ok(Opened { file, metadata })
}

/// The bytes of the regular file `path`, refusing one larger than `max_bytes` before reading it
/// (and reading at most one byte past the limit, should it grow meanwhile).
pub fn read_input(
    path: &Path,
    what: &'static str,
    max_bytes: u64,
    follow_links: bool,
) -> Result<Vec<u8>, InputError> {
    let oversized = || InputError::Oversized {
        path: path.to_path_buf(),
        what,
        max_bytes,
    };
    let Opened { file, metadata } = open_input(path, what, follow_links)?;
    if metadata.len() > max_bytes {
        return Err(oversized());
    }
    let mut bytes = Vec::with_capacity(metadata.len() as usize);
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|source| InputError::Read {
            path: path.to_path_buf(),
            what,
            source,
        })?;
    if bytes.len() as u64 > max_bytes {
        return Err(oversized());
    }
    Ok(bytes)
}

/// What `path` is, when that explains why it could not be opened.
fn describe(path: &Path, what: &'static str, follow_links: bool) -> Option<InputError> {
    let own = std::fs::symlink_metadata(path).ok()?;
    if own.file_type().is_symlink() && !follow_links {
        return Some(link_error(path, what));
    }
    let metadata = std::fs::metadata(path).ok()?;
    (!metadata.is_file()).then(|| InputError::NotRegular {
        path: path.to_path_buf(),
        what,
        kind: kind_of(&metadata),
        target: link_target(path),
    })
}

fn link_error(path: &Path, what: &'static str) -> InputError {
    InputError::Link {
        path: path.to_path_buf(),
        what,
        target: std::fs::read_link(path).ok(),
    }
}

/// Where `path` leads when it is a symbolic link.
pub(super) fn link_target(path: &Path) -> Option<PathBuf> {
    let own = std::fs::symlink_metadata(path).ok()?;
    if !own.file_type().is_symlink() {
        return None;
    }
    std::fs::canonicalize(path)
        .ok()
        .or_else(|| std::fs::read_link(path).ok())
}

pub(super) fn kind_of(metadata: &Metadata) -> &'static str {
    if metadata.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = metadata.file_type();
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_over_the_limit_is_refused_before_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.json");
        // A sparse file: its size says 1 GiB, reading it would take seconds and the memory.
        std::fs::File::create(&path)
            .unwrap()
            .set_len(1 << 30)
            .unwrap();
        let started = std::time::Instant::now();
        let err = read_input(&path, "scene file", 1 << 20, true).unwrap_err();
        assert!(matches!(err, InputError::Oversized { .. }), "{err}");
        assert!(started.elapsed() < std::time::Duration::from_millis(100));
        std::fs::write(&path, b"{}").unwrap();
        assert_eq!(read_input(&path, "scene file", 2, true).unwrap(), b"{}");
    }

    #[cfg(unix)]
    #[test]
    fn devices_folders_and_refused_links_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("zero.obj");
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let err = read_input(&link, "mesh file", 1 << 20, true)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("zero.obj: the mesh file is a character device, not a regular file (it links to /dev/zero)"),
            "{err}"
        );
        let err = read_input(dir.path(), "scene file", 10, true)
            .unwrap_err()
            .to_string();
        assert!(err.contains("the scene file is a folder"), "{err}");
        let data = dir.path().join("data.csv");
        std::fs::write(&data, b"1").unwrap();
        let linked = dir.path().join("linked.csv");
        std::os::unix::fs::symlink(&data, &linked).unwrap();
        assert_eq!(read_input(&linked, "data file", 10, true).unwrap(), b"1");
        let err = read_input(&linked, "data file", 10, false)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("linked.csv: the data file is a symbolic link"),
            "{err}"
        );
    }
}
