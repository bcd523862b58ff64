//! SCPI over any transport: line I/O with a length limit, IEEE 488.2 definite-length blocks, and
//! the `*IDN?` identity.
//!
//! Everything here treats the instrument's bytes as untrusted: lines are bounded, block lengths
//! are capped before anything is allocated, and every failure names the device and what was
//! being waited for.

mod block;
mod idn;
mod port;

pub use block::{BlockError, BlockHeader, parse_block, parse_block_header};
pub use idn::{Identity, IdentityError};
pub use port::{DEFAULT_MAX_LINE_BYTES, ScpiPort};

use std::time::Duration;

/// What went wrong talking SCPI to a device.
#[derive(Debug, thiserror::Error)]
pub enum ScpiError {
    #[error("{device}: {action} failed: {source}")]
    Io {
        device: String,
        action: String,
        source: std::io::Error,
    },
    #[error(
        "{device}: no answer within {timeout:?} while waiting for {waiting_for}; is the instrument on, \
         and does it understand this dialect?"
    )]
    Timeout {
        device: String,
        waiting_for: String,
        timeout: Duration,
    },
    #[error("{device}: the connection closed while waiting for {waiting_for}")]
    Closed { device: String, waiting_for: String },
    #[error(
        "{device}: a reply line to {waiting_for} is longer than {limit} bytes without a newline"
    )]
    LineTooLong {
        device: String,
        waiting_for: String,
        limit: usize,
    },
    #[error("{device}: the reply to {waiting_for} is not text: {preview}")]
    NotText {
        device: String,
        waiting_for: String,
        preview: String,
    },
    #[error("{device}: the data block for {waiting_for} is malformed: {source}")]
    Block {
        device: String,
        waiting_for: String,
        source: BlockError,
    },
    #[error("{device}: unexpected reply to {command}: {reply:?} ({expected})")]
    BadReply {
        device: String,
        command: String,
        reply: String,
        expected: String,
    },
}

/// The first bytes of a reply, printable, for error messages.
pub(crate) fn preview(bytes: &[u8]) -> String {
    const SHOWN: usize = 48;
    let shown = &bytes[..bytes.len().min(SHOWN)];
    let mut text: String = shown.escape_ascii().to_string();
    if bytes.len() > SHOWN {
        text.push_str(&format!("... ({} bytes)", bytes.len()));
    }
    text
}
