//! Faults the binary mock rig can put on its link (`tprf mock-rig --binary --fault ...`), each
//! on the histogram frame of a given sequence number, after the firmware made it:
//! `drop:SEQ` (the frame never reaches the host: the host sees a gap in the sequence numbers),
//! `corrupt:SEQ` (one bit of the frame's counts flipped on the wire, the COBS framing intact:
//! its CRC-16 no longer matches), `hang-up:SEQ` (the port closes after that frame: the host's
//! port goes away mid-stream); and one on the board rather than the link, `interlock-open:N`
//! (the safety interlock opens once the pulser has fired its N-th burst: the firmware disarms,
//! and the host's next Fire is refused).

use tprf_protocol::decode_frame;

/// The kind byte of a histogram frame (`tprf_protocol`'s `Response::Histogram`).
const HISTOGRAM_KIND: u8 = 0x85;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RigFault {
    Drop(u32),
    Corrupt(u32),
    HangUp(u32),
    /// The interlock opens after this many bursts.
    InterlockOpen(u32),
}

impl RigFault {
    /// `drop:SEQ`, `corrupt:SEQ` or `hang-up:SEQ`.
    pub fn parse(text: &str) -> Result<RigFault, String> {
        let (what, seq) = text.split_once(':').ok_or_else(|| {
            format!(
                "{text:?}: give drop:SEQ, corrupt:SEQ or hang-up:SEQ (a frame's sequence number), \
                 or interlock-open:N (after the N-th burst)"
            )
        })?;
        let seq: u32 = seq
            .parse()
            .map_err(|_| format!("{text:?}: {seq:?} is not a sequence number (0, 1, 2, ...)"))?;
        match what {
            "drop" => Ok(RigFault::Drop(seq)),
            "corrupt" => Ok(RigFault::Corrupt(seq)),
            "hang-up" => Ok(RigFault::HangUp(seq)),
            "interlock-open" => Ok(RigFault::InterlockOpen(seq)),
            other => Err(format!(
                "{text:?}: {other:?} is not a fault: drop, corrupt, hang-up or interlock-open"
            )),
        }
    }
}

/// What to do with one frame on the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultAction {
    Send,
    Drop,
    SendThenHangUp,
}

/// The faults of one run, applied as frames pass.
#[derive(Debug, Clone, Default)]
pub struct RigFaults(Vec<RigFault>);

impl RigFaults {
    pub fn new(faults: Vec<RigFault>) -> RigFaults {
        RigFaults(faults)
    }

    /// After how many bursts the interlock opens, if a fault says so.
    pub fn interlock_opens_after(&self) -> Option<u32> {
        self.0
            .iter()
            .filter_map(|f| match *f {
                RigFault::InterlockOpen(n) => Some(n),
                _ => None,
            })
            .min()
    }

    /// Decide on one encoded frame (COBS bytes and its closing zero), corrupting it in place
    /// when asked.
    pub fn apply(&self, frame: &mut [u8]) -> FaultAction {
        let Some(seq) = histogram_sequence(frame) else {
            return FaultAction::Send;
        };
        let mut action = FaultAction::Send;
        for fault in &self.0 {
            match *fault {
                RigFault::Drop(s) if s == seq => return FaultAction::Drop,
                RigFault::Corrupt(s) if s == seq => flip_a_count_bit(frame),
                RigFault::HangUp(s) if s == seq => action = FaultAction::SendThenHangUp,
                _ => {}
            }
        }
        action
    }
}

/// The sequence number of a histogram frame, or `None` for any other frame.
pub fn histogram_sequence(frame: &[u8]) -> Option<u32> {
    let mut copy = frame.to_vec();
    let raw = decode_frame(&mut copy).ok()?;
    if raw.kind != HISTOGRAM_KIND || raw.body.len() < 5 {
        return None;
    }
    Some(u32::from_le_bytes(raw.body[1..5].try_into().ok()?))
}

/// Flip one bit of a data byte (not a COBS code byte, and never to zero) about two thirds of
/// the way into the frame, where the counts are: the framing still decodes, the CRC does not.
fn flip_a_count_bit(frame: &mut [u8]) {
    let end = frame.iter().position(|&b| b == 0).unwrap_or(frame.len());
    let target = end * 2 / 3;
    let mut code_at = 0usize;
    let mut i = 0usize;
    while i < end {
        if i == code_at {
            code_at = i + usize::from(frame[i]).max(1);
        } else if i >= target {
            frame[i] ^= if frame[i] == 1 { 2 } else { 1 };
            return;
        }
        i += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tprf_protocol::{DecodeError, HistogramFrame, MAX_FRAME_LEN, Response};

    fn frame(seq: u32) -> Vec<u8> {
        let mut h = HistogramFrame::zeroed();
        h.sequence = seq;
        for (i, c) in h.counts.iter_mut().flatten().enumerate() {
            *c = (i as u32 * 7919) & 0xFF_FFFF;
        }
        let mut out = vec![0u8; MAX_FRAME_LEN];
        let n = h.encode(&mut out).unwrap();
        out.truncate(n);
        out
    }

    #[test]
    fn a_corrupted_frame_fails_its_crc_and_others_pass_untouched() {
        let faults = RigFaults::new(vec![
            RigFault::Corrupt(3),
            RigFault::Drop(4),
            RigFault::HangUp(5),
        ]);
        let mut f = frame(3);
        let before = f.clone();
        assert_eq!(faults.apply(&mut f), FaultAction::Send);
        assert_ne!(f, before);
        assert_eq!(f.iter().filter(|&&b| b == 0).count(), 1, "still one frame");
        let err = Response::decode(&mut f).unwrap_err();
        assert!(matches!(err, DecodeError::Crc { .. }), "{err:?}");
        let mut f = frame(2);
        assert_eq!(faults.apply(&mut f), FaultAction::Send);
        assert_eq!(f, frame(2));
        assert_eq!(faults.apply(&mut frame(4)), FaultAction::Drop);
        assert_eq!(faults.apply(&mut frame(5)), FaultAction::SendThenHangUp);
    }

    #[test]
    fn faults_parse_or_say_what_is_wrong() {
        assert_eq!(RigFault::parse("drop:7"), Ok(RigFault::Drop(7)));
        assert_eq!(RigFault::parse("hang-up:0"), Ok(RigFault::HangUp(0)));
        assert!(RigFault::parse("drop").unwrap_err().contains("drop:SEQ"));
        assert!(
            RigFault::parse("burn:3")
                .unwrap_err()
                .contains("not a fault")
        );
        assert!(
            RigFault::parse("corrupt:x")
                .unwrap_err()
                .contains("not a sequence")
        );
    }
}
