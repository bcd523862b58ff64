//! The histogram frame queue between the sensor and the USB link: a fixed ring of `N` frames.
//! When the host does not drain it fast enough new frames are dropped (not the queued ones) and
//! counted; every frame assembled takes a sequence number, sent or not, so the host sees each
//! drop as a gap.

use tprf_protocol::{BINS, CHANNELS, HistogramFrame};

pub struct FrameQueue<const N: usize> {
    frames: [HistogramFrame; N],
    head: usize,
    len: usize,
    produced: u32,
    dropped: u32,
}

impl<const N: usize> Default for FrameQueue<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> FrameQueue<N> {
    pub const fn new() -> Self {
        FrameQueue {
            frames: [const { HistogramFrame::zeroed() }; N],
            head: 0,
            len: 0,
            produced: 0,
            dropped: 0,
        }
    }

    /// Queues a frame (or counts it dropped when full); returns its sequence number.
    pub fn push(
        &mut self,
        sensor_id: u8,
        timestamp_us: u64,
        counts: &[[u32; BINS]; CHANNELS],
    ) -> u32 {
        let sequence = self.produced;
        self.produced = self.produced.wrapping_add(1);
        if self.len == N {
            self.dropped = self.dropped.wrapping_add(1);
            return sequence;
        }
        let slot = &mut self.frames[(self.head + self.len) % N];
        slot.sensor_id = sensor_id;
        slot.sequence = sequence;
        slot.timestamp_us = timestamp_us;
        slot.counts = *counts;
        self.len += 1;
        sequence
    }

    /// Counts a frame the sensor lost before it was complete: it takes a sequence number too.
    pub fn lost(&mut self) {
        self.produced = self.produced.wrapping_add(1);
        self.dropped = self.dropped.wrapping_add(1);
    }

    /// The oldest queued frame, left in place until [`FrameQueue::pop`].
    pub fn front(&self) -> Option<&HistogramFrame> {
        (self.len > 0).then(|| &self.frames[self.head])
    }

    pub fn pop(&mut self) {
        if self.len > 0 {
            self.head = (self.head + 1) % N;
            self.len -= 1;
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn produced(&self) -> u32 {
        self.produced
    }

    pub fn dropped(&self) -> u32 {
        self.dropped
    }
}
