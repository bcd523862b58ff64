//! Sub-packets to frames. The sensor sends a histogram frame as 30 sub-packets of 128 bytes:
//! sub-packet n carries byte `n / 10` (0 low, 1 middle, 2 high) of the 24-bit counts of channel
//! `n % 10`. A frame is complete when all 30 arrived once each; a repeated sub-packet or a
//! restart at 0 before the end drops the partial frame (never merged into the next).

use tprf_protocol::{BINS, CHANNELS};

pub const SUBPACKETS: usize = CHANNELS * 3;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AssembleError {
    /// A sub-packet number above 29.
    BadNumber(u8),
    /// A sub-packet seen twice before the frame completed: the partial frame was dropped.
    Repeated(u8),
}

pub struct HistogramAssembler {
    counts: [[u32; BINS]; CHANNELS],
    seen: u32,
}

impl Default for HistogramAssembler {
    fn default() -> Self {
        Self::new()
    }
}

impl HistogramAssembler {
    pub const fn new() -> Self {
        HistogramAssembler {
            counts: [[0; BINS]; CHANNELS],
            seen: 0,
        }
    }

    pub fn reset(&mut self) {
        self.seen = 0;
        self.counts = [[0; BINS]; CHANNELS];
    }

    /// Adds one sub-packet. Returns the frame's counts when this sub-packet completed it.
    pub fn push(
        &mut self,
        number: u8,
        payload: &[u8; BINS],
    ) -> Result<Option<&[[u32; BINS]; CHANNELS]>, AssembleError> {
        let n = number as usize;
        if n >= SUBPACKETS {
            self.reset();
            return Err(AssembleError::BadNumber(number));
        }
        if self.seen & (1 << n) != 0 {
            // Keep this sub-packet as the start of a new frame: a sensor that restarted sends 0.
            self.reset();
            self.add(n, payload);
            return Err(AssembleError::Repeated(number));
        }
        self.add(n, payload);
        if self.seen == (1 << SUBPACKETS) - 1 {
            self.seen = 0;
            return Ok(Some(&self.counts));
        }
        Ok(None)
    }

    fn add(&mut self, n: usize, payload: &[u8; BINS]) {
        if self.seen == 0 {
            self.counts = [[0; BINS]; CHANNELS];
        }
        self.seen |= 1 << n;
        let (channel, shift) = (n % CHANNELS, 8 * (n / CHANNELS));
        for (c, &b) in self.counts[channel].iter_mut().zip(payload) {
            *c |= (b as u32) << shift;
        }
    }
}
