//! Splitting a byte stream into frames at the zero delimiters, in a fixed buffer: what both the
//! firmware's USB receive path and the host's serial reader feed bytes into.

/// A frame longer than the reader's buffer was dropped (the reader resynchronised at its end).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameTooLong;

/// Accumulates bytes up to the next zero delimiter. `N` bounds the frame length: use
/// [`crate::MAX_FRAME_LEN`] to accept every message, or less on a side that only needs requests.
pub struct FrameReader<const N: usize> {
    buf: [u8; N],
    len: usize,
    overflowed: bool,
}

impl<const N: usize> Default for FrameReader<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> FrameReader<N> {
    pub const fn new() -> Self {
        FrameReader {
            buf: [0; N],
            len: 0,
            overflowed: false,
        }
    }

    /// Feeds one byte. At a delimiter it returns the frame's bytes (delimiter excluded) for
    /// [`crate::decode_frame`], or `FrameTooLong` if the frame did not fit; runs of delimiters
    /// (an idle line, or the start of a stream) yield nothing.
    pub fn push(&mut self, byte: u8) -> Option<Result<&mut [u8], FrameTooLong>> {
        if byte != 0 {
            if self.len < N {
                self.buf[self.len] = byte;
                self.len += 1;
            } else {
                self.overflowed = true;
            }
            return None;
        }
        let len = core::mem::take(&mut self.len);
        if core::mem::take(&mut self.overflowed) {
            return Some(Err(FrameTooLong));
        }
        if len == 0 {
            return None;
        }
        Some(Ok(&mut self.buf[..len]))
    }

    /// Bytes of the frame in progress (0 between frames).
    pub fn pending(&self) -> usize {
        self.len
    }
}
