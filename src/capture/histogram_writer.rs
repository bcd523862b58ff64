//! Recording a histogram capture frame by frame: each frame's counts (and raw source lines) first,
//! then `capture.json` naming them, each written atomically, so the bundle on disk is valid after
//! every frame and an interrupted capture keeps every frame already written.
//!
//! A live stream can ask for two more things: a stream log (`stream.raw.txt`, every byte as it
//! arrived, appended; `capture.json` vouches for the prefix it names), and a pace for
//! `capture.json` ([`HistogramWriter::pace_manifest`]): the manifest lists every frame, so
//! rewriting it after each of thousands of frames costs time growing with the capture; paced,
//! it is rewritten when the pause since the last write is long beside what that write cost,
//! and always by `finish` and `abandon`. The frame files are written as each frame arrives.
//!
//! The manifest's frame and gap entries are not held in memory: they wait in an anonymous file
//! ([`RecordSpool`]) and are read back into each `capture.json` as it is written, so a capture's
//! memory does not grow with its length. [`HistogramWriter::finish`] and
//! [`HistogramWriter::abandon`] hence return a [`HistogramSummary`], not the whole manifest.

use super::atomic::write_file;
use super::histogram::{
    BINARY_STREAM_LOG_FILE, BinWidth, ChipFrameInfo, FrameRecord, GapRecord, HistogramFrame,
    HistogramManifest, MAX_BINS, MAX_ZONES, STREAM_LOG_FILE, StreamLog, check_pose,
    frame_file_names, gap_file_name,
};
use super::histogram_csv::frame_csv;
use super::manifest::{CaptureKind, FORMAT_NAME, FORMAT_VERSION, Imported};
use super::record_spool::RecordSpool;
use super::writer::{start_bundle, write_source_copy};
use super::{CaptureError, sha256_hex, utc_now_rfc3339};
use sha2::Digest;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// What every frame of a histogram capture shares.
#[derive(Debug, Clone, PartialEq)]
pub struct HistogramHeader {
    /// The device, or `import:KIND:FILE`.
    pub resource: String,
    pub sensor_model: String,
    pub bins: usize,
    pub bin_width: BinWidth,
    pub zones: usize,
    pub zone_grid: Option<[usize; 2]>,
    pub reference: bool,
    /// Frames asked for, for a live capture.
    pub frames_requested: Option<u32>,
}

/// What a frame's source says about it besides the frame itself.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameSource {
    pub chip: Option<ChipFrameInfo>,
    pub source_time: Option<f64>,
    pub source_position: Option<String>,
    /// The source lines that made the frame, exactly as received.
    pub raw: Option<String>,
}

pub struct HistogramWriter {
    dir: PathBuf,
    /// Everything of `capture.json` but its frames and gaps (its two lists stay empty).
    manifest: HistogramManifest,
    frames: RecordSpool<FrameRecord>,
    gaps: RecordSpool<GapRecord>,
    log: Option<LogFile>,
    pace: Option<Pace>,
}

/// What a closed histogram capture holds, without its per-frame entries (those are in its
/// `capture.json`; [`crate::capture::read_capture`] reads them back).
#[derive(Debug, Clone, PartialEq)]
pub struct HistogramSummary {
    pub resource: String,
    pub complete: bool,
    pub interruption: Option<String>,
    pub frames: u32,
    pub gaps: u32,
    pub bins: usize,
    pub zones: usize,
    pub bin_width: BinWidth,
}

/// The open stream log and the running checksum of what was appended.
struct LogFile {
    name: &'static str,
    file: std::fs::File,
    hash: sha2::Sha256,
    bytes: u64,
}

/// When `capture.json` was last written and what that cost.
struct Pace {
    /// Never rewritten more often than this.
    min_interval: Duration,
    /// The pause after a write is at least this many times the write's own time.
    cost_ratio: u32,
    last: Option<(Instant, Duration)>,
    /// Frames or gaps added since the last write.
    unwritten: bool,
}

impl HistogramWriter {
    /// Start a bundle in `dir` (created if needed; refused if it already holds a capture), with
    /// the copy of an imported source when there is one, and write its `capture.json` with no
    /// frames, `complete: false`.
    pub fn create(
        dir: &Path,
        header: HistogramHeader,
        imported: Option<(Imported, &[u8])>,
    ) -> Result<HistogramWriter, CaptureError> {
        let refuse = |problem: String| CaptureError::Refused {
            path: dir.to_path_buf(),
            problem,
        };
        if header.bins == 0 || header.bins > MAX_BINS {
            return Err(refuse(format!("{} bins per histogram", header.bins)));
        }
        if header.zones == 0 || header.zones > MAX_ZONES {
            return Err(refuse(format!("{} zones per frame", header.zones)));
        }
        if let Some([rows, columns]) = header.zone_grid
            && rows * columns != header.zones
        {
            return Err(refuse(format!(
                "a {rows} x {columns} zone grid does not hold {} zones",
                header.zones
            )));
        }
        if let BinWidth::Reported { seconds } = header.bin_width
            && !(seconds.is_finite() && seconds > 0.0)
        {
            return Err(refuse(format!("bin width {seconds} s")));
        }
        start_bundle(dir)?;
        let imported = match imported {
            Some((imported, bytes)) => Some(write_source_copy(dir, imported, bytes)?),
            None => None,
        };
        let manifest = HistogramManifest {
            format: FORMAT_NAME.to_string(),
            format_version: FORMAT_VERSION,
            kind: CaptureKind::Histogram,
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            complete: false,
            interruption: None,
            frames_requested: header.frames_requested,
            started_utc: utc_now_rfc3339(),
            ended_utc: None,
            resource: header.resource,
            imported,
            sensor_model: header.sensor_model,
            bins: header.bins,
            bin_width: header.bin_width,
            zones: header.zones,
            zone_grid: header.zone_grid,
            reference: header.reference,
            frames: Vec::new(),
            gaps: Vec::new(),
            stream_log: None,
        };
        let mut writer = HistogramWriter {
            dir: dir.to_path_buf(),
            manifest,
            frames: RecordSpool::create(dir)?,
            gaps: RecordSpool::create(dir)?,
            log: None,
            pace: None,
        };
        writer.write_manifest()?;
        Ok(writer)
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> u32 {
        self.frames.len()
    }

    /// Gaps recorded so far.
    pub fn gaps_written(&self) -> u32 {
        self.gaps.len()
    }

    /// Start the stream log (`stream.raw.txt`): every byte given to [`Self::append_stream`]
    /// is kept, and each `capture.json` names how many and their SHA-256.
    pub fn start_stream_log(&mut self) -> Result<(), CaptureError> {
        self.start_log(STREAM_LOG_FILE)
    }

    /// The same for a binary stream (`stream.raw.bin`: the rig protocol's frames as received).
    pub fn start_binary_stream_log(&mut self) -> Result<(), CaptureError> {
        self.start_log(BINARY_STREAM_LOG_FILE)
    }

    fn start_log(&mut self, name: &'static str) -> Result<(), CaptureError> {
        let path = self.dir.join(name);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|source| CaptureError::Io {
                path,
                action: "creating the stream log",
                source,
            })?;
        self.log = Some(LogFile {
            name,
            file,
            hash: sha2::Sha256::new(),
            bytes: 0,
        });
        self.manifest.stream_log = Some(StreamLog {
            file: name.to_string(),
            bytes: 0,
            sha256: super::sha256_hex(b""),
        });
        self.write_manifest()
    }

    /// Append bytes as they arrived to the stream log (refused when none was started).
    pub fn append_stream(&mut self, bytes: &[u8]) -> Result<(), CaptureError> {
        let Some(log) = &mut self.log else {
            let path = self.dir.join(STREAM_LOG_FILE);
            return Err(CaptureError::Refused {
                path,
                problem: "no stream log was started".to_string(),
            });
        };
        let path = self.dir.join(log.name);
        log.file
            .write_all(bytes)
            .map_err(|source| CaptureError::Io {
                path,
                action: "appending to the stream log",
                source,
            })?;
        log.hash.update(bytes);
        log.bytes += bytes.len() as u64;
        Ok(())
    }

    /// Rewrite `capture.json` after a frame or gap only when at least `min_interval` has
    /// passed since the last write and the pause is at least `cost_ratio` times what the last
    /// write took, so the manifest costs a bounded share of the time however long the capture
    /// grows. `finish` and `abandon` always write it; so does [`Self::flush`].
    pub fn pace_manifest(&mut self, min_interval: Duration, cost_ratio: u32) {
        self.pace = Some(Pace {
            min_interval,
            cost_ratio,
            last: None,
            unwritten: false,
        });
    }

    /// Write `capture.json` now if frames or gaps were added since it was last written.
    pub fn flush(&mut self) -> Result<(), CaptureError> {
        match &self.pace {
            Some(p) if p.unwritten => self.write_manifest(),
            _ => Ok(()),
        }
    }

    /// After a frame or gap: write `capture.json` now, or leave it to the pace.
    fn manifest_after_add(&mut self) -> Result<(), CaptureError> {
        if let Some(p) = &mut self.pace {
            p.unwritten = true;
            if let Some((at, cost)) = p.last {
                let wait = p.min_interval.max(cost * p.cost_ratio);
                if at.elapsed() < wait {
                    return Ok(());
                }
            }
        }
        self.write_manifest()
    }

    /// Add one frame (its `index` is ignored: frames are numbered in the order added). Refused,
    /// with nothing written, when its shape does not match the header or a pose is not rigid.
    pub fn add_frame(
        &mut self,
        frame: &HistogramFrame,
        source: FrameSource,
    ) -> Result<(), CaptureError> {
        let index = self.frames.len() + 1;
        let (csv_name, raw_name) = frame_file_names(index);
        let refuse = |problem: String| CaptureError::Refused {
            path: self.dir.join(&csv_name),
            problem: format!("frame {index}: {problem}"),
        };
        let m = &self.manifest;
        if frame.zones.len() != m.zones || frame.zones.iter().any(|z| z.len() != m.bins) {
            return Err(refuse(format!(
                "the capture has {} zones of {} bins",
                m.zones, m.bins
            )));
        }
        match &frame.reference {
            Some(r) if !m.reference || r.len() != m.bins => {
                return Err(refuse(format!(
                    "a reference of {} bins where the capture has {}",
                    r.len(),
                    if m.reference { "that many" } else { "none" }
                )));
            }
            None if m.reference => return Err(refuse("no reference channel".to_string())),
            _ => {}
        }
        let counts = frame
            .zones
            .iter()
            .flatten()
            .chain(frame.reference.iter().flatten());
        if let Some(bad) = counts.copied().find(|c| !c.is_finite()) {
            return Err(refuse(format!("a count of {bad}")));
        }
        if let Some(pose) = &frame.parameters.pose {
            check_pose(pose).map_err(refuse)?;
        }
        if let Some((name, v)) = frame.parameters.values.iter().find(|(_, v)| !v.is_finite()) {
            return Err(refuse(format!("value {name} is {v}")));
        }
        let csv = frame_csv(&frame.zones, frame.reference.as_deref(), m.bins);
        write_file(&self.dir, &csv_name, csv.as_bytes())?;
        let (raw, raw_sha256) = match &source.raw {
            Some(text) => {
                write_file(&self.dir, &raw_name, text.as_bytes())?;
                (Some(raw_name), Some(sha256_hex(text.as_bytes())))
            }
            None => (None, None),
        };
        self.frames.push(&FrameRecord {
            index,
            acquired_utc: frame.acquired_utc.clone(),
            source_time: source.source_time,
            source_position: source.source_position,
            temperature_c: frame.temperature_c,
            chip: source.chip,
            on_chip: frame.on_chip.clone(),
            parameters: frame.parameters.clone(),
            csv_sha256: sha256_hex(csv.as_bytes()),
            csv: csv_name,
            raw,
            raw_sha256,
        })?;
        self.manifest_after_add()
    }

    /// Record a stretch of the source that made no frame, its lines kept in `gap-NNNN.raw.txt`.
    pub fn add_gap(
        &mut self,
        source_position: String,
        problem: String,
        raw: &str,
    ) -> Result<(), CaptureError> {
        let index = self.gaps.len() + 1;
        let name = gap_file_name(index);
        write_file(&self.dir, &name, raw.as_bytes())?;
        self.gaps.push(&GapRecord {
            index,
            after_frame: self.frames.len(),
            source_position,
            problem,
            raw_sha256: sha256_hex(raw.as_bytes()),
            raw: name,
        })?;
        self.manifest_after_add()
    }

    /// Close the capture: complete when every requested frame was taken (for an import, when
    /// the whole source was read, which is what calling this says).
    pub fn finish(mut self) -> Result<HistogramSummary, CaptureError> {
        let taken = self.frames.len();
        match self.manifest.frames_requested {
            Some(requested) if taken != requested => {
                self.manifest.complete = false;
                self.manifest.interruption = Some(format!("{taken} of {requested} frames taken"));
            }
            _ => self.manifest.complete = true,
        }
        self.manifest.ended_utc = Some(utc_now_rfc3339());
        self.write_manifest()?;
        Ok(self.summary())
    }

    /// Close an interrupted capture: every frame so far kept, `complete: false`, and why.
    pub fn abandon(mut self, why: &str) -> Result<HistogramSummary, CaptureError> {
        self.manifest.complete = false;
        self.manifest.interruption = Some(why.to_string());
        self.manifest.ended_utc = Some(utc_now_rfc3339());
        self.write_manifest()?;
        Ok(self.summary())
    }

    fn summary(&self) -> HistogramSummary {
        let m = &self.manifest;
        HistogramSummary {
            resource: m.resource.clone(),
            complete: m.complete,
            interruption: m.interruption.clone(),
            frames: self.frames.len(),
            gaps: self.gaps.len(),
            bins: m.bins,
            zones: m.zones,
            bin_width: m.bin_width,
        }
    }

    /// Write `capture.json`, the stream log first made durable up to what it will vouch for.
    fn write_manifest(&mut self) -> Result<(), CaptureError> {
        let started = Instant::now();
        if let Some(log) = &mut self.log {
            let path = self.dir.join(log.name);
            log.file.sync_data().map_err(|source| CaptureError::Io {
                path,
                action: "syncing the stream log",
                source,
            })?;
            self.manifest.stream_log = Some(StreamLog {
                file: log.name.to_string(),
                bytes: log.bytes,
                sha256: super::hex_string(&log.hash.clone().finalize()),
            });
        }
        let m = &self.manifest;
        let on_disk = ManifestOnDisk {
            format: &m.format,
            format_version: m.format_version,
            kind: m.kind,
            tool_version: &m.tool_version,
            complete: m.complete,
            interruption: &m.interruption,
            frames_requested: m.frames_requested,
            started_utc: &m.started_utc,
            ended_utc: &m.ended_utc,
            resource: &m.resource,
            imported: m.imported.as_ref(),
            sensor_model: &m.sensor_model,
            bins: m.bins,
            bin_width: m.bin_width,
            zones: m.zones,
            zone_grid: m.zone_grid,
            reference: m.reference,
            frames: self.frames.as_seq(),
            gaps: self.gaps.as_seq(),
            stream_log: m.stream_log.as_ref(),
        };
        super::writer::write_manifest_json(&self.dir, &on_disk)?;
        if let Some(p) = &mut self.pace {
            p.last = Some((Instant::now(), started.elapsed()));
            p.unwritten = false;
        }
        Ok(())
    }
}

/// [`HistogramManifest`] as it is written, field for field in its order, its frames and gaps
/// read from their spools (a test checks the bytes are those of the manifest read back).
#[derive(serde::Serialize)]
struct ManifestOnDisk<'a> {
    format: &'a str,
    format_version: u32,
    kind: CaptureKind,
    tool_version: &'a str,
    complete: bool,
    interruption: &'a Option<String>,
    frames_requested: Option<u32>,
    started_utc: &'a str,
    ended_utc: &'a Option<String>,
    resource: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    imported: Option<&'a Imported>,
    sensor_model: &'a str,
    bins: usize,
    bin_width: BinWidth,
    zones: usize,
    zone_grid: Option<[usize; 2]>,
    reference: bool,
    frames: super::record_spool::SpooledSeq<'a, FrameRecord>,
    gaps: super::record_spool::SpooledSeq<'a, GapRecord>,
    #[serde(skip_serializing_if = "Option::is_none")]
    stream_log: Option<&'a StreamLog>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::histogram::RecordParameters;
    use crate::capture::{CaptureData, read_capture};

    fn header() -> HistogramHeader {
        HistogramHeader {
            resource: "test".to_string(),
            sensor_model: "tmf8820".to_string(),
            bins: 4,
            bin_width: BinWidth::Uncalibrated,
            zones: 2,
            zone_grid: Some([1, 2]),
            reference: true,
            frames_requested: Some(3),
        }
    }

    fn frame(scale: f64) -> HistogramFrame {
        HistogramFrame {
            index: 0,
            acquired_utc: None,
            zones: vec![vec![scale, 2.0, 3.0, 4.0], vec![5.0, 6.0, 7.0, scale * 8.0]],
            reference: Some(vec![1.0, 0.0, 0.0, 0.0]),
            on_chip: Vec::new(),
            temperature_c: Some(24.0),
            parameters: RecordParameters::default(),
        }
    }

    #[test]
    fn an_interrupted_capture_keeps_its_frames_and_a_bad_frame_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let bundle = dir.path().join("h");
        let mut writer = HistogramWriter::create(&bundle, header(), None).unwrap();
        writer
            .add_frame(&frame(1.0), FrameSource::default())
            .unwrap();
        let mut skewed = frame(2.0);
        skewed.parameters.pose = Some([
            [2.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]);
        let err = writer
            .add_frame(&skewed, FrameSource::default())
            .unwrap_err();
        assert!(
            err.to_string()
                .contains("frame 2: pose's rotation is not orthonormal"),
            "{err}"
        );
        assert!(!bundle.join("histogram-0002.csv").exists());
        writer
            .add_frame(&frame(3.0), FrameSource::default())
            .unwrap();
        // Read back mid-capture, as after a crash: every frame so far, complete false.
        let read = read_capture(&bundle).unwrap();
        assert!(!read.manifest.complete());
        let CaptureData::Histogram(h) = &read.data else {
            panic!("a histogram capture")
        };
        assert_eq!(h.frames.len(), 2);
        assert_eq!(h.frames[1].zones[1][3], 24.0);
        let closed = writer.finish().unwrap();
        assert_eq!(closed.interruption.as_deref(), Some("2 of 3 frames taken"));
        assert!(!closed.complete);
    }

    #[test]
    fn capture_json_from_the_spools_is_the_manifest_serialized_whole() {
        let dir = tempfile::tempdir().unwrap();
        let bundle = dir.path().join("h");
        let mut writer = HistogramWriter::create(&bundle, header(), None).unwrap();
        writer.start_stream_log().unwrap();
        writer.append_stream(b"#Raw,...\n").unwrap();
        let mut f = frame(1.0);
        f.parameters.values.insert("distance_m".to_string(), 0.25);
        f.on_chip.push(crate::capture::OnChipResult {
            zone: 2,
            target: 1,
            distance_m: 0.1 + 0.2,
            confidence: 255.0,
        });
        writer
            .add_frame(
                &f,
                FrameSource {
                    source_position: Some("line 3".to_string()),
                    raw: Some("a\nb\n".to_string()),
                    ..FrameSource::default()
                },
            )
            .unwrap();
        writer
            .add_gap(
                "lines 9-10".to_string(),
                "a repeated line".to_string(),
                "x\n",
            )
            .unwrap();
        writer
            .add_frame(&frame(2.0), FrameSource::default())
            .unwrap();
        let summary = writer.abandon("stopped").unwrap();
        assert_eq!((summary.frames, summary.gaps), (2, 1));
        let written = std::fs::read(bundle.join(crate::capture::MANIFEST_FILE)).unwrap();
        let read = read_capture(&bundle).unwrap();
        let manifest = read.manifest.as_histogram().unwrap();
        assert_eq!(manifest.frames.len(), 2);
        assert_eq!(manifest.gaps[0].after_frame, 1);
        assert_eq!(manifest.frames[0].on_chip[0].distance_m, 0.1 + 0.2);
        let mut whole = serde_json::to_vec_pretty(manifest).unwrap();
        whole.push(b'\n');
        assert_eq!(
            String::from_utf8(written).unwrap(),
            String::from_utf8(whole).unwrap()
        );
        // The spools are anonymous: nothing but the bundle's own files is in its folder.
        let mut names: Vec<String> = std::fs::read_dir(&bundle)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                "capture.json",
                "gap-0001.raw.txt",
                "histogram-0001.csv",
                "histogram-0001.raw.txt",
                "histogram-0002.csv",
                "stream.raw.txt"
            ]
        );
    }

    #[test]
    fn a_header_that_cannot_hold_its_zones_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let mut h = header();
        h.zone_grid = Some([3, 3]);
        let err = HistogramWriter::create(&dir.path().join("h"), h, None)
            .err()
            .unwrap();
        assert!(
            err.to_string()
                .contains("3 x 3 zone grid does not hold 2 zones"),
            "{err}"
        );
    }
}
