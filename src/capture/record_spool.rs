//! The per-frame and per-gap entries of a histogram capture's `capture.json`, kept on disk rather
//! than in memory while the capture runs: each entry appended as one line of JSON to an anonymous
//! file in the bundle's folder (removed by the system when the writer closes or the process
//! dies), and read back one at a time whenever `capture.json` is written. A long live capture's
//! memory then stays flat (the soak in BENCHMARKS.md) instead of growing by about 1 kB a frame.

use serde::Serialize;
use serde::de::DeserializeOwned;
use serde::ser::{Error as _, SerializeSeq};
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use super::CaptureError;

/// Entries of one kind (`T`), in the order added.
pub(crate) struct RecordSpool<T> {
    file: File,
    /// Where the spool lives (for error messages: the file itself has no name).
    dir: PathBuf,
    /// Bytes of whole entries written: what is read back.
    bytes: u64,
    len: u32,
    _entry: PhantomData<T>,
}

impl<T: Serialize + DeserializeOwned> RecordSpool<T> {
    /// An empty spool in `dir` (the bundle's folder, so it is on the bundle's file system).
    pub(crate) fn create(dir: &Path) -> Result<RecordSpool<T>, CaptureError> {
        let file = tempfile::tempfile_in(dir).map_err(|source| CaptureError::Io {
            path: dir.to_path_buf(),
            action: "creating the anonymous file that holds the manifest's entries",
            source,
        })?;
        Ok(RecordSpool {
            file,
            dir: dir.to_path_buf(),
            bytes: 0,
            len: 0,
            _entry: PhantomData,
        })
    }

    pub(crate) fn len(&self) -> u32 {
        self.len
    }

    /// Append one entry. On failure the spool is as before (a partial line past `bytes` is
    /// never read and is overwritten by the next entry).
    pub(crate) fn push(&mut self, entry: &T) -> Result<(), CaptureError> {
        let mut line = serde_json::to_vec(entry).map_err(|e| CaptureError::Io {
            path: self.dir.clone(),
            action: "encoding a manifest entry",
            source: std::io::Error::other(e),
        })?;
        line.push(b'\n');
        let written = (&self.file)
            .seek(SeekFrom::Start(self.bytes))
            .and_then(|_| (&self.file).write_all(&line));
        written.map_err(|source| CaptureError::Io {
            path: self.dir.clone(),
            action: "appending a manifest entry to its anonymous file",
            source,
        })?;
        self.bytes += line.len() as u64;
        self.len += 1;
        Ok(())
    }

    /// The entries as a JSON array, read back one at a time while `serde_json` writes them.
    pub(crate) fn as_seq(&self) -> SpooledSeq<'_, T> {
        SpooledSeq(self)
    }

    fn for_each(&self, mut each: impl FnMut(T) -> std::io::Result<()>) -> std::io::Result<()> {
        (&self.file).seek(SeekFrom::Start(0))?;
        let mut reader = BufReader::new((&self.file).take(self.bytes));
        let mut line = Vec::new();
        for _ in 0..self.len {
            line.clear();
            reader.read_until(b'\n', &mut line)?;
            let entry = serde_json::from_slice(&line).map_err(std::io::Error::other)?;
            each(entry)?;
        }
        Ok(())
    }
}

/// A spool serialized as the array `capture.json` lists (the same bytes a `Vec<T>` gives).
pub(crate) struct SpooledSeq<'a, T>(&'a RecordSpool<T>);

impl<T: Serialize + DeserializeOwned> Serialize for SpooledSeq<'_, T> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut seq = serializer.serialize_seq(Some(self.0.len as usize))?;
        let mut failed = None;
        let read = self.0.for_each(|entry| {
            seq.serialize_element(&entry).map_err(|e| {
                let message = e.to_string();
                failed = Some(e);
                std::io::Error::other(message)
            })
        });
        if let Some(e) = failed {
            return Err(e);
        }
        read.map_err(|e| S::Error::custom(format!("reading the manifest's entries back: {e}")))?;
        seq.end()
    }
}
