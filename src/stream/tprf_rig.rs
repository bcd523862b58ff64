//! Recording histogram frames from tprf's own rig (`tprf capture --dialect tprf-rig`): identify
//! the board, start its TMF882x stream, and write every frame into a histogram capture as it
//! arrives, the bytes as received kept in the bundle's binary stream log (`stream.raw.bin`).
//!
//! Every frame carries the firmware's sequence number, which counts every frame it assembled,
//! sent or not. A jump in the numbers is recorded as a gap saying which numbers are missing
//! (frames the firmware dropped when its queue was full, or lost on the link); a frame that
//! fails its checks (a corrupted frame: its CRC-16) is refused, never written as a frame, and
//! recorded as a gap with its bytes in hex. The capture stops when the requested frames are in,
//! when asked to (Ctrl-C), when the port fails or goes away (a disconnect), or when no frame has
//! come for the frame timeout; in every case but the first it is closed `complete: false`, every
//! frame already written kept.

use crate::capture::{
    BinWidth, CaptureError, FrameSource, HistogramFrame, HistogramHeader, HistogramSummary,
    HistogramWriter, RecordParameters, utc_now_rfc3339,
};
use crate::device::rig::{Incoming, RigError, RigLink};
use crate::device::transport::Transport;
use std::path::Path;
use std::time::{Duration, Instant};

/// The SPAD map streamed unless told otherwise: map 1, the TMF8820's 3 x 3 zones.
pub const DEFAULT_SPAD_MAP: u8 = 1;
/// Frames per second asked of the firmware unless told otherwise: at 400 kHz the Pico reads a
/// frame in about 100 ms (firmware/README.md), so 5 leaves room.
pub const DEFAULT_RATE_HZ: u16 = 5;
/// Bytes of a refused frame kept in its gap's file (as hex), at most.
const MAX_REFUSED_BYTES_KEPT: usize = 8192;
/// How often a heartbeat goes to the firmware while streaming (its watchdog only matters while
/// armed; this keeps the link's liveness visible either way).
const HEARTBEAT_EVERY: Duration = Duration::from_millis(500);

#[derive(Debug, Clone)]
pub struct RigCaptureSettings {
    pub frames: u32,
    pub spad_map: u8,
    pub rate_hz: u16,
    /// The capture ends when no frame has come for this long.
    pub frame_timeout: Duration,
    pub bin_width: BinWidth,
    /// `capture.json` is rewritten at most this often (it is always written at the end).
    pub manifest_interval: Duration,
}

impl RigCaptureSettings {
    pub fn new(frames: u32) -> RigCaptureSettings {
        RigCaptureSettings {
            frames,
            spad_map: DEFAULT_SPAD_MAP,
            rate_hz: DEFAULT_RATE_HZ,
            frame_timeout: Duration::from_secs(5),
            bin_width: BinWidth::Uncalibrated,
            manifest_interval: Duration::from_millis(250),
        }
    }
}

pub use super::stop::Stop;

/// What a recording did.
#[derive(Debug)]
pub struct RigCaptureOutcome {
    pub manifest: HistogramSummary,
    pub stop: Stop,
    /// Frames refused by their checks (CRC, COBS, length).
    pub refused_frames: u32,
    /// Sequence numbers missing between the frames received.
    pub missing_frames: u64,
    /// The firmware's own count of frames it dropped, from its status at the end (when it
    /// still answered).
    pub firmware_dropped: Option<u32>,
    pub bytes: u64,
    /// The board that answered Identify.
    pub identity: tprf_protocol::Identity,
}

/// Failures before any frame could be recorded: the rig did not identify, has no sensor, or
/// refused the stream; or the bundle could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RigCaptureError {
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error(
        "{port}: the rig has no TMF882x sensor (Identify says capabilities 0x{capabilities:02x}), so it streams no histograms"
    )]
    NoSensor { port: String, capabilities: u8 },
    #[error(transparent)]
    Capture(#[from] CaptureError),
}

/// The header of a capture of the rig's stream.
pub fn header(resource: &str, settings: &RigCaptureSettings) -> HistogramHeader {
    HistogramHeader {
        resource: resource.to_string(),
        sensor_model: "tmf8820".to_string(),
        bins: tprf_protocol::BINS,
        bin_width: settings.bin_width,
        zones: tprf_protocol::CHANNELS - 1,
        zone_grid: Some([3, 3]),
        reference: true,
        frames_requested: Some(settings.frames),
    }
}

/// A frame's counts as the capture holds them: channel 0 the reference, 1-9 the zones.
pub fn capture_frame(frame: &tprf_protocol::HistogramFrame) -> HistogramFrame {
    let as_f64 = |row: &[u32]| row.iter().map(|&c| f64::from(c)).collect::<Vec<f64>>();
    HistogramFrame {
        index: 0,
        acquired_utc: Some(utc_now_rfc3339()),
        zones: frame.counts[1..].iter().map(|r| as_f64(r)).collect(),
        reference: Some(as_f64(&frame.counts[0])),
        on_chip: Vec::new(),
        temperature_c: None,
        parameters: RecordParameters::default(),
    }
}

/// Where a frame is in the stream, as its record says it: `sequence N` first, so a reader can
/// find the firmware's number.
pub fn source_position(sequence: u32, first_byte: u64, bytes: usize) -> String {
    format!(
        "sequence {sequence}, stream bytes {}-{}",
        first_byte + 1,
        first_byte + bytes as u64
    )
}

/// Record `settings.frames` frames from the rig on `port` into a new bundle at `dir`.
pub fn record<T: Transport>(
    port: T,
    dir: &Path,
    settings: &RigCaptureSettings,
    stop_requested: &dyn Fn() -> bool,
    on_frame: &mut dyn FnMut(u32),
) -> Result<RigCaptureOutcome, RigCaptureError> {
    let mut link = RigLink::new(port);
    let resource = link.describe().to_string();
    let identity = link.identify()?;
    if !identity.capabilities.sensor() {
        return Err(RigCaptureError::NoSensor {
            port: resource,
            capabilities: identity.capabilities.0,
        });
    }
    // Anything the rig was still sending from an earlier session goes before the capture.
    link.stop_stream()?;
    while link.next_incoming(Duration::from_millis(50))?.is_some() {}
    let before = link.status()?;
    let mut writer = HistogramWriter::create(dir, header(&resource, settings), None)?;
    writer.start_binary_stream_log()?;
    writer.pace_manifest(settings.manifest_interval, 20);
    // The log holds every byte from the rig, its replies to Identify and GetStatus included.
    let identified = link.take_received();
    writer.append_stream(&identified)?;
    let mut bytes = identified.len() as u64;
    link.start_stream(settings.spad_map, settings.rate_hz)?;
    let mut state = Sequence {
        expected: before.frames_produced,
        refused_since_frame: 0,
    };
    let (mut taken, mut refused, mut missing) = (0u32, 0u32, 0u64);
    let mut last_frame = Instant::now();
    let mut last_heartbeat = Instant::now();
    let stop = loop {
        // Bytes received so far go to the log first, so each frame's position is in it.
        let received = link.take_received();
        writer.append_stream(&received)?;
        bytes += received.len() as u64;
        if taken >= settings.frames {
            break Stop::Complete;
        }
        if stop_requested() {
            break Stop::Interrupted;
        }
        if last_frame.elapsed() >= settings.frame_timeout {
            break Stop::NoFrames(format!(
                "{resource}: no histogram frame for {} s",
                settings.frame_timeout.as_secs_f64()
            ));
        }
        if last_heartbeat.elapsed() >= HEARTBEAT_EVERY {
            last_heartbeat = Instant::now();
            match link.heartbeat() {
                // A lost or corrupted reply (it shows as a refused frame) is not the end of
                // the stream; a port that fails is.
                Ok(()) | Err(RigError::NoReply { .. }) => {}
                Err(e @ RigError::Io { .. }) => break Stop::Port(e.to_string()),
                Err(e) => break Stop::Port(format!("{e} (to a heartbeat)")),
            }
            continue;
        }
        let next = match link.next_incoming(Duration::from_millis(100)) {
            Ok(Some(next)) => next,
            Ok(None) => continue,
            Err(e) => break Stop::Port(e.to_string()),
        };
        match next {
            Incoming::Histogram {
                frame,
                wire_bytes,
                ends_at,
            } => {
                let seq = frame.sequence;
                if let Some((first, count)) = state.gap_before(seq) {
                    missing += count;
                    writer.add_gap(
                        format!("sequence {first}-{}", first as u64 + count - 1),
                        state.describe_gap(first, count, seq),
                        "",
                    )?;
                }
                state.took(seq);
                // The frame's bytes are in the log before the frame is listed.
                let received = link.take_received();
                writer.append_stream(&received)?;
                bytes += received.len() as u64;
                writer.add_frame(
                    &capture_frame(&frame),
                    FrameSource {
                        chip: None,
                        source_time: Some(frame.timestamp_us as f64),
                        source_position: Some(source_position(
                            seq,
                            ends_at.saturating_sub(wire_bytes as u64),
                            wire_bytes,
                        )),
                        raw: None,
                    },
                )?;
                taken += 1;
                last_frame = Instant::now();
                on_frame(taken);
            }
            Incoming::Refused { error, bytes: raw } => {
                refused += 1;
                state.refused_since_frame += 1;
                writer.add_gap(
                    format!(
                        "a frame of {} bytes after sequence {}",
                        raw.len(),
                        state.last()
                    ),
                    format!("refused: {error}; its bytes are kept here in hex"),
                    &hex_lines(&raw),
                )?;
            }
            Incoming::TooLong => {
                refused += 1;
                state.refused_since_frame += 1;
                writer.add_gap(
                    format!("after sequence {}", state.last()),
                    "refused: a frame longer than any message of the protocol (its bytes are in the stream log)"
                        .to_string(),
                    "",
                )?;
            }
            // A reply to nothing: the firmware's answer to a frame it could not decode, or a
            // late one; it is in the stream log.
            Incoming::Stray { .. } => {}
        }
    };
    // Best effort: a rig that went away answers nothing.
    let firmware_dropped = match &stop {
        Stop::Port(_) => None,
        _ => {
            let stopped = link.stop_stream().is_ok();
            let status = link.status().ok().filter(|_| stopped);
            let received = link.take_received();
            writer.append_stream(&received)?;
            bytes += received.len() as u64;
            status.map(|s| s.frames_dropped.saturating_sub(before.frames_dropped))
        }
    };
    let manifest = match stop.reason() {
        None => writer.finish()?,
        Some(why) => writer.abandon(&format!(
            "{why}; {taken} of {} frames taken",
            settings.frames
        ))?,
    };
    Ok(RigCaptureOutcome {
        manifest,
        stop,
        refused_frames: refused,
        missing_frames: missing,
        firmware_dropped,
        bytes,
        identity,
    })
}

/// The sequence numbers seen so far.
struct Sequence {
    /// The number the next frame should carry.
    expected: u32,
    /// Frames refused since the last good one (their numbers cannot be read: they are among
    /// the next gap's).
    refused_since_frame: u32,
}

impl Sequence {
    /// The missing numbers before a frame numbered `seq`: (first, how many).
    fn gap_before(&self, seq: u32) -> Option<(u32, u64)> {
        (seq != self.expected).then(|| {
            if seq > self.expected {
                (self.expected, u64::from(seq - self.expected))
            } else {
                // The numbers went back (the firmware restarted, or wrapped): nothing is known
                // missing, but the break is recorded.
                (seq, 0)
            }
        })
    }

    fn describe_gap(&self, first: u32, count: u64, seq: u32) -> String {
        if count == 0 {
            return format!(
                "the sequence went back from {} to {seq}: the firmware restarted?",
                self.expected
            );
        }
        let refused = match self.refused_since_frame {
            0 => String::new(),
            n => format!(
                "; {n} of them a frame refused by its checks, recorded as the gap before this one"
            ),
        };
        let numbers = if count == 1 {
            format!("sequence number {first} missing")
        } else {
            format!(
                "sequence numbers {first}-{} missing",
                u64::from(first) + count - 1
            )
        };
        let frames = if count == 1 {
            "1 frame".to_string()
        } else {
            format!("{count} frames")
        };
        format!("{numbers} ({frames} dropped by the firmware or lost on the link{refused})")
    }

    fn took(&mut self, seq: u32) {
        self.expected = seq.wrapping_add(1);
        self.refused_since_frame = 0;
    }

    /// The number of the last frame taken (or the one before the first).
    fn last(&self) -> i64 {
        i64::from(self.expected) - 1
    }
}

/// Bytes as hex, 32 to a line.
fn hex_lines(bytes: &[u8]) -> String {
    let kept = &bytes[..bytes.len().min(MAX_REFUSED_BYTES_KEPT)];
    let mut out = String::with_capacity(kept.len() * 2 + kept.len() / 16 + 64);
    for chunk in kept.chunks(32) {
        for b in chunk {
            out.push_str(&format!("{b:02x}"));
        }
        out.push('\n');
    }
    if kept.len() < bytes.len() {
        out.push_str(&format!(
            "... {} more bytes (in the stream log)\n",
            bytes.len() - kept.len()
        ));
    }
    out
}
