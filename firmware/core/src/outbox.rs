//! The transmit side: replies first, then queued histogram frames, each encoded into one frame
//! buffer that drains into whatever the USB link accepts. Nothing is encoded while the buffer
//! still holds unsent bytes, which is the back-pressure that fills the frame queue.

use tprf_protocol::{EncodeError, Identity, MAX_FRAME_LEN, Response, Status};

use crate::queue::FrameQueue;

/// A reply to one request (histograms go through the frame queue instead).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    Identity(Identity),
    Ack {
        of: u8,
    },
    Refused {
        of: u8,
        code: tprf_protocol::ErrorCode,
    },
    Status(Status),
}

impl Reply {
    fn encode(&self, tag: u16, out: &mut [u8]) -> Result<usize, EncodeError> {
        let r = match *self {
            Reply::Identity(id) => Response::Identity(id),
            Reply::Ack { of } => Response::Ack { of },
            Reply::Refused { of, code } => Response::Refused { of, code },
            Reply::Status(s) => Response::Status(s),
        };
        r.encode(tag, out)
    }
}

/// Replies waiting for the link; a host sends one request at a time, so a few suffice.
const REPLY_SLOTS: usize = 8;

pub struct Outbox {
    buf: [u8; MAX_FRAME_LEN],
    start: usize,
    end: usize,
    replies: [Option<(u16, Reply)>; REPLY_SLOTS],
    reply_head: usize,
    reply_len: usize,
    replies_dropped: u32,
}

impl Default for Outbox {
    fn default() -> Self {
        Self::new()
    }
}

impl Outbox {
    pub const fn new() -> Self {
        Outbox {
            buf: [0; MAX_FRAME_LEN],
            start: 0,
            end: 0,
            replies: [None; REPLY_SLOTS],
            reply_head: 0,
            reply_len: 0,
            replies_dropped: 0,
        }
    }

    /// Queues a reply; when all slots are taken (a host flooding requests without reading) the
    /// new reply is dropped and counted.
    pub fn reply(&mut self, tag: u16, reply: Reply) {
        if self.reply_len == REPLY_SLOTS {
            self.replies_dropped = self.replies_dropped.wrapping_add(1);
            return;
        }
        self.replies[(self.reply_head + self.reply_len) % REPLY_SLOTS] = Some((tag, reply));
        self.reply_len += 1;
    }

    pub fn replies_dropped(&self) -> u32 {
        self.replies_dropped
    }

    /// Whether bytes of an encoded frame are still waiting for the link.
    pub fn busy(&self) -> bool {
        self.start < self.end
    }

    /// Writes as much as `write` accepts (it returns how many bytes it took, 0 when the link is
    /// full); returns the number of bytes written.
    pub fn transmit<const N: usize>(
        &mut self,
        queue: &mut FrameQueue<N>,
        write: &mut impl FnMut(&[u8]) -> usize,
    ) -> usize {
        let mut total = 0;
        loop {
            if self.start < self.end {
                let n = write(&self.buf[self.start..self.end]).min(self.end - self.start);
                if n == 0 {
                    return total;
                }
                self.start += n;
                total += n;
                continue;
            }
            let encoded = if self.reply_len > 0 {
                let slot = self.replies[self.reply_head].take();
                self.reply_head = (self.reply_head + 1) % REPLY_SLOTS;
                self.reply_len -= 1;
                slot.map(|(tag, r)| r.encode(tag, &mut self.buf))
            } else if let Some(frame) = queue.front() {
                let r = frame.encode(&mut self.buf);
                queue.pop();
                Some(r)
            } else {
                return total;
            };
            // MAX_FRAME_LEN holds every message, so encoding cannot fail; were it ever to, the
            // message is skipped rather than sending a partial frame.
            if let Some(Ok(n)) = encoded {
                self.start = 0;
                self.end = n;
            }
        }
    }
}
