//! The histogram frame: one TMF882x measurement's 10 channels x 128 bins of counts, with the
//! sequence number the host uses to detect frames the firmware had to drop.

use crate::error::{DecodeError, EncodeError};
use crate::frame::{RawFrame, encode_frame};
use crate::wire::{Reader, expect_len};

/// Channels per frame: channel 0 the optical reference, 1-9 the zones of a 3x3 SPAD map.
pub const CHANNELS: usize = 10;
/// Time bins per channel.
pub const BINS: usize = 128;

pub(crate) const BODY_LEN: usize = 1 + 4 + 8 + CHANNELS * BINS * 4;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HistogramFrame {
    /// Which sensor on the board (0 for a single-sensor bridge).
    pub sensor_id: u8,
    /// Counts every frame the firmware assembled, sent or dropped: a gap means dropped frames.
    pub sequence: u32,
    /// Microseconds since the firmware started, when the last sub-packet was read.
    pub timestamp_us: u64,
    /// `counts[channel][bin]`; the sensor's counts are 24-bit, u32 leaves room for summing.
    pub counts: [[u32; BINS]; CHANNELS],
}

impl HistogramFrame {
    pub const fn zeroed() -> Self {
        HistogramFrame {
            sensor_id: 0,
            sequence: 0,
            timestamp_us: 0,
            counts: [[0; BINS]; CHANNELS],
        }
    }

    /// Encodes this frame (unsolicited, tag 0) into `out`, which [`crate::MAX_FRAME_LEN`] bytes
    /// always suffice for; returns the bytes written.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        encode_frame(out, crate::response::kind::HISTOGRAM, 0, BODY_LEN, |w| {
            w.u8(self.sensor_id);
            w.u32(self.sequence);
            w.u64(self.timestamp_us);
            for channel in &self.counts {
                for &c in channel {
                    w.u32(c);
                }
            }
        })
    }

    /// Decodes the body of a checked histogram frame into `self` (in place: a frame is 5 KB).
    pub fn read_from(&mut self, frame: &RawFrame<'_>) -> Result<(), DecodeError> {
        expect_len(frame.kind, frame.body, BODY_LEN)?;
        let mut r = Reader::new(frame.body);
        self.sensor_id = r.u8();
        self.sequence = r.u32();
        self.timestamp_us = r.u64();
        for channel in self.counts.iter_mut() {
            for c in channel.iter_mut() {
                *c = r.u32();
            }
        }
        Ok(())
    }
}
