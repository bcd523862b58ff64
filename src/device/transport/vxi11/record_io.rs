//! Moving ONC RPC records over a byte stream: a reader that gathers bytes until a whole record
//! (see [`super::rpc::take_record`]) is there, never holding more than one record's bound, and
//! a writer of one record. Used by the VXI-11 client and by the mock's VXI-11 server alike.

use super::rpc::{RpcError, frame_record, take_record};
use std::io::{self, Read, Write};

/// The largest fragment written: RFC 5531 allows 2^31 - 1; smaller fragments cost nothing.
const MAX_FRAGMENT: usize = 1 << 20;

/// Bytes read from the stream that do not yet make a record.
#[derive(Debug, Default)]
pub struct RecordReader {
    pending: Vec<u8>,
}

impl RecordReader {
    pub fn new() -> Self {
        RecordReader::default()
    }

    /// Whether part of a record has arrived (for a server's deadline on unfinished messages).
    pub fn has_partial(&self) -> bool {
        !self.pending.is_empty()
    }

    /// A whole record already buffered, if there is one.
    pub fn buffered_record(&mut self, limit: usize) -> io::Result<Option<Vec<u8>>> {
        match take_record(&self.pending, limit) {
            Ok(Some((record, used))) => {
                self.pending.drain(..used);
                Ok(Some(record))
            }
            Ok(None) => Ok(None),
            Err(e) => {
                self.pending.clear();
                Err(invalid(e))
            }
        }
    }

    /// One read from `stream`, then the record it completed, if any. `Ok(None)`: more is
    /// needed. The end of the stream is `UnexpectedEof`; a timeout passes through as the
    /// stream reports it (`WouldBlock` or `TimedOut`).
    pub fn poll(&mut self, stream: &mut impl Read, limit: usize) -> io::Result<Option<Vec<u8>>> {
        if let Some(record) = self.buffered_record(limit)? {
            return Ok(Some(record));
        }
        crate::device::transport::read_more::read_more(stream, &mut self.pending, "record")?;
        self.buffered_record(limit)
    }
}

fn invalid(e: RpcError) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, e)
}

/// Write `message` as one record.
pub fn write_record(stream: &mut impl Write, message: &[u8]) -> io::Result<()> {
    stream.write_all(&frame_record(message, MAX_FRAGMENT))?;
    stream.flush()
}
