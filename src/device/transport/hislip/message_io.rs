//! Moving HiSLIP messages over a byte stream: a reader that gathers bytes until one whole
//! message (see [`super::message::take_message`]) is there, refusing an oversized payload as
//! soon as its header arrives, and a writer of one message. Used by the client and by the
//! mock's HiSLIP server alike.

use super::message::{Header, MessageType, encode_message, take_message};
use std::io::{self, Read, Write};

/// Bytes read from a channel that do not yet make a message.
#[derive(Debug, Default)]
pub struct MessageReader {
    pending: Vec<u8>,
}

impl MessageReader {
    pub fn new() -> Self {
        MessageReader::default()
    }

    /// Whether part of a message has arrived (for a server's deadline on unfinished messages).
    pub fn has_partial(&self) -> bool {
        !self.pending.is_empty()
    }

    /// A whole message already buffered, if there is one.
    pub fn buffered(&mut self, max_payload: u64) -> io::Result<Option<(Header, Vec<u8>)>> {
        match take_message(&self.pending, max_payload) {
            Ok(Some((header, payload, used))) => {
                let payload = payload.to_vec();
                self.pending.drain(..used);
                Ok(Some((header, payload)))
            }
            Ok(None) => Ok(None),
            Err(e) => {
                self.pending.clear();
                Err(io::Error::new(io::ErrorKind::InvalidData, e))
            }
        }
    }

    /// One read from `stream`, then the message it completed, if any. The end of the stream is
    /// `UnexpectedEof`; a timeout passes through as the stream reports it.
    pub fn poll(
        &mut self,
        stream: &mut impl Read,
        max_payload: u64,
    ) -> io::Result<Option<(Header, Vec<u8>)>> {
        if let Some(message) = self.buffered(max_payload)? {
            return Ok(Some(message));
        }
        crate::device::transport::read_more::read_more(stream, &mut self.pending, "message")?;
        self.buffered(max_payload)
    }
}

/// Write one message.
pub fn write_message(
    stream: &mut impl Write,
    kind: MessageType,
    control: u8,
    parameter: u32,
    payload: &[u8],
) -> io::Result<()> {
    stream.write_all(&encode_message(kind, control, parameter, payload))?;
    stream.flush()
}
