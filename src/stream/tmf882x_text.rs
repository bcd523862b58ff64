//! Recording the ams TMF882x Arduino text stream live (`tprf capture --dialect tmf882x-text`):
//! bytes from a serial port, cut into lines, read by the importer's own parser
//! ([`AmsParser`]), each frame or gap written to a histogram capture as soon as its last line
//! arrives, and every byte kept in the bundle's stream log. What each damaged stretch becomes is
//! in `docs/tmf882x-text.md`.
//!
//! The recorder stops when the requested frames are in, when asked to (Ctrl-C), when the port
//! fails or goes away, or when no frame has completed for the frame timeout (a silent port, or
//! one sending something that is not this stream); in every case but the first the capture is
//! closed `complete: false` with the reason, every frame already written kept.

use crate::capture::{
    BinWidth, CaptureError, FrameSource, HistogramHeader, HistogramSummary, HistogramWriter,
    utc_now_rfc3339,
};
use crate::device::transport::Transport;
use crate::import::ams_text::{self, AmsParser, Piece};
use crate::stream::lines::LineSplitter;
use std::io;
use std::path::Path;
use std::time::{Duration, Instant};

/// The `--dialect` name.
pub const DIALECT: &str = "tmf882x-text";
/// The ams Arduino driver's rate, used when the resource string gives none.
pub const DEFAULT_BAUD: u32 = 1_000_000;
/// Longer than any line of the stream (an `#Obj` line of 78 numbers is under 1 kB).
pub const MAX_LINE_BYTES: usize = crate::import::ams_text::MAX_LINE_BYTES;
/// How long one read waits, so a stop request is seen within it.
const POLL: Duration = Duration::from_millis(100);

#[derive(Debug, Clone)]
pub struct TextCaptureSettings {
    pub frames: u32,
    /// The capture ends when no frame has completed for this long.
    pub frame_timeout: Duration,
    pub bin_width: BinWidth,
    /// `capture.json` is rewritten at most this often (it is always written at the end).
    pub manifest_interval: Duration,
}

impl TextCaptureSettings {
    pub fn new(frames: u32) -> TextCaptureSettings {
        TextCaptureSettings {
            frames,
            frame_timeout: Duration::from_secs(5),
            bin_width: BinWidth::Uncalibrated,
            manifest_interval: Duration::from_millis(250),
        }
    }
}

pub use super::stop::Stop;

/// What a recording did.
#[derive(Debug)]
pub struct TextCaptureOutcome {
    pub manifest: HistogramSummary,
    pub stop: Stop,
    /// Lines between frames that were neither `#Raw` nor `#Obj`.
    pub skipped_lines: usize,
    pub bytes: u64,
}

impl TextCaptureOutcome {
    /// The reason the capture is incomplete, as `capture.json` says it, if it is.
    pub fn interruption(&self) -> Option<&str> {
        self.manifest.interruption.as_deref()
    }
}

/// The header of a capture of this stream from `resource`.
pub fn header(resource: &str, settings: &TextCaptureSettings) -> HistogramHeader {
    HistogramHeader {
        resource: resource.to_string(),
        sensor_model: "tmf8820".to_string(),
        bins: ams_text::BINS,
        bin_width: settings.bin_width,
        zones: ams_text::CHANNELS - 1,
        zone_grid: Some([3, 3]),
        reference: true,
        frames_requested: Some(settings.frames),
    }
}

/// Record `settings.frames` frames from `port` into a new bundle at `dir`. `stop_requested` is
/// polled between reads; `on_frame` is told each frame's number as it is written. An error is
/// returned only when the bundle itself cannot be written; a port's failure is a [`Stop`].
pub fn record(
    port: &mut dyn Transport,
    dir: &Path,
    settings: &TextCaptureSettings,
    stop_requested: &dyn Fn() -> bool,
    on_frame: &mut dyn FnMut(u32),
) -> Result<TextCaptureOutcome, CaptureError> {
    let resource = port.describe();
    let mut writer = HistogramWriter::create(dir, header(&resource, settings), None)?;
    writer.start_stream_log()?;
    writer.pace_manifest(settings.manifest_interval, 20);
    let mut recorder = Recorder {
        writer,
        parser: AmsParser::new(),
        wanted: settings.frames,
        taken: 0,
    };
    let mut lines = LineSplitter::new(MAX_LINE_BYTES);
    let mut buffer = vec![0u8; 16 * 1024];
    let mut bytes: u64 = 0;
    let mut last_frame = Instant::now();
    let mut since_frame = (0u64, 0usize); // bytes and lines since the last frame
    let stop = 'reading: loop {
        if recorder.taken >= settings.frames {
            break Stop::Complete;
        }
        if stop_requested() {
            break Stop::Interrupted;
        }
        if last_frame.elapsed() >= settings.frame_timeout {
            break Stop::NoFrames(no_frames(&resource, settings.frame_timeout, since_frame));
        }
        let wait = settings
            .frame_timeout
            .saturating_sub(last_frame.elapsed())
            .clamp(Duration::from_millis(1), POLL);
        if let Err(e) = port.set_timeout(wait) {
            break Stop::Port(format!("{resource}: setting the read timeout: {e}"));
        }
        let n = match port.read(&mut buffer) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                ) =>
            {
                continue;
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => break Stop::Port(e.to_string()),
        };
        recorder.writer.append_stream(&buffer[..n])?;
        bytes += n as u64;
        since_frame.0 += n as u64;
        let mut pieces = Vec::new();
        lines.push(&buffer[..n], |line| {
            since_frame.1 += 1;
            pieces.extend(recorder.parser.push_line(line));
        });
        for piece in pieces {
            if recorder.put(piece)? {
                last_frame = Instant::now();
                since_frame = (0, 0);
                on_frame(recorder.taken);
            }
            if recorder.taken >= settings.frames {
                // Anything after the last frame asked for is in the stream log only.
                continue 'reading;
            }
        }
    };
    let manifest = match stop.reason() {
        None => recorder.writer.finish()?,
        Some(why) => {
            // The frame being gathered when the stream stopped is a gap, with its lines.
            if let Some(partial) = lines.take_partial()
                && let Some(piece) = recorder.parser.push_line(&partial)
            {
                recorder.put(piece)?;
            }
            let end = format!("the stream stopped mid-frame: {why}");
            if let Some(piece) = recorder.parser.end(&end) {
                recorder.put(piece)?;
            }
            let taken = recorder.taken;
            recorder.writer.abandon(&format!(
                "{why}; {taken} of {} frames taken",
                settings.frames
            ))?
        }
    };
    Ok(TextCaptureOutcome {
        manifest,
        stop,
        skipped_lines: recorder.parser.skipped_lines(),
        bytes,
    })
}

/// The message for a stream that made no frame in time, saying what did arrive.
fn no_frames(resource: &str, timeout: Duration, (bytes, lines): (u64, usize)) -> String {
    let t = timeout.as_secs_f64();
    if bytes == 0 {
        format!("{resource}: the port was silent for {t} s (no byte arrived)")
    } else {
        format!(
            "{resource}: no complete frame for {t} s ({bytes} bytes, {lines} lines arrived since \
             the last one): is it the ams TMF882x text stream, at the port's baud rate?"
        )
    }
}

/// The writer and the parser, with the count of frames written.
struct Recorder {
    writer: HistogramWriter,
    parser: AmsParser,
    wanted: u32,
    taken: u32,
}

impl Recorder {
    /// Write a frame (true) or a gap (false); frames beyond those wanted are not written.
    fn put(&mut self, piece: Piece) -> Result<bool, CaptureError> {
        match piece {
            Piece::Frame(mut f) if self.taken < self.wanted => {
                f.frame.acquired_utc = Some(utc_now_rfc3339());
                self.writer.add_frame(
                    &f.frame,
                    FrameSource {
                        chip: Some(f.chip),
                        source_time: None,
                        source_position: Some(format!("stream line {}", f.first_line)),
                        raw: Some(f.raw),
                    },
                )?;
                self.taken += 1;
                Ok(true)
            }
            Piece::Frame(_) => Ok(false),
            Piece::Gap(g) => {
                self.writer.add_gap(
                    format!("stream lines {}-{}", g.first_line, g.last_line),
                    g.problem,
                    &g.raw,
                )?;
                Ok(false)
            }
        }
    }
}
