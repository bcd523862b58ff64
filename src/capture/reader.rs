//! Reading a capture back: the manifest parsed strictly (version 1 and 2, either kind), every
//! data file checked against its SHA-256, the raw bytes decoded and compared with the CSV row by
//! row, a histogram frame's counts parsed and its shape checked.

use super::histogram::{
    BINARY_STREAM_LOG_FILE, BinWidth, HistogramCapture, HistogramFrame, HistogramManifest,
    MAX_BINS, MAX_ZONES, STREAM_LOG_FILE, check_pose, frame_file_names, gap_file_name,
};
use super::histogram_csv::parse_frame_csv;
use super::manifest::{
    CaptureKind, FORMAT_NAME, FORMAT_VERSION, Imported, Manifest, OLDEST_FORMAT_VERSION,
    ScopeManifest, ShotRecord, shot_file_names, source_copy_name,
};
use super::{CaptureError, MANIFEST_FILE, sha256_hex};
use crate::device::scope::{Dialect, MAX_POINTS, Preamble, VoltsFormula, Waveform};
use crate::files::{InputError, Opened, open_input};
use crate::json_file;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The most a `capture.json` may be: thousands of shots of a few kilobytes each fit many
/// times over; a larger one is refused before it is read.
const MAX_MANIFEST_BYTES: u64 = 256 << 20;
// Every string of a manifest is capped by `check_manifest_text` before the typed checks run.
use super::text_limits::{check_manifest_text, check_raw_lines};
/// The longest number in a data CSV (`-1.2345678901234567e-308` is 24 bytes), with its comma.
const MAX_NUMBER_BYTES: u64 = 32;
/// The longest row of a waveform CSV: two numbers and a newline.
const MAX_CSV_ROW_BYTES: u64 = 2 * MAX_NUMBER_BYTES;
/// A frame's or gap's raw source lines (no size is recorded for them).
const MAX_RAW_TEXT_BYTES: u64 = 64 << 20;

/// One shot as recorded.
#[derive(Debug, Clone)]
pub struct Shot {
    pub record: ShotRecord,
    pub waveform: Waveform,
}

/// What a capture holds, by kind.
#[derive(Debug, Clone)]
pub enum CaptureData {
    Scope(Vec<Shot>),
    Histogram(HistogramCapture),
}

/// A whole capture, every file verified. `manifest` and `data` are of the same kind.
#[derive(Debug, Clone)]
pub struct Capture {
    pub dir: PathBuf,
    pub manifest: Manifest,
    pub data: CaptureData,
    /// Files in the folder the manifest does not list (a shot written but not yet recorded
    /// when the capture was killed), sorted; temporary files are in `temporary_files`.
    pub unlisted_files: Vec<String>,
    /// Temporary files a writer left behind (killed before renaming them into place), sorted.
    pub temporary_files: Vec<String>,
}

impl Capture {
    /// The shots of a scope capture; none for a histogram capture.
    pub fn shots(&self) -> &[Shot] {
        match &self.data {
            CaptureData::Scope(shots) => shots,
            CaptureData::Histogram(_) => &[],
        }
    }

    pub fn scope_manifest(&self) -> Option<&ScopeManifest> {
        self.manifest.as_scope()
    }

    pub fn histogram(&self) -> Option<&HistogramCapture> {
        match &self.data {
            CaptureData::Histogram(h) => Some(h),
            CaptureData::Scope(_) => None,
        }
    }
}

/// The fields that say how to read the rest: format, version and (from version 2) kind.
#[derive(Deserialize)]
struct Probe {
    format: String,
    format_version: u32,
    #[serde(default)]
    kind: Option<CaptureKind>,
}

/// Parse and check `capture.json`'s bytes, of any version read and either kind; `path` names
/// it in errors.
pub fn parse_manifest(bytes: &[u8], path: &Path) -> Result<Manifest, CaptureError> {
    let corrupt = |problem: String| CaptureError::Corrupt {
        path: path.to_path_buf(),
        problem,
    };
    let probe: Probe = json_file::parse_bytes(path, bytes).map_err(CaptureError::Manifest)?;
    // Every string and name of either kind capped before the typed reading carries them on.
    let text: serde_json::Value =
        json_file::parse_bytes(path, bytes).map_err(CaptureError::Manifest)?;
    check_manifest_text(&text).map_err(corrupt)?;
    drop(text);
    if probe.format != FORMAT_NAME
        || !(OLDEST_FORMAT_VERSION..=FORMAT_VERSION).contains(&probe.format_version)
    {
        return Err(corrupt(format!(
            "format {:?} version {} is not {FORMAT_NAME:?} version {OLDEST_FORMAT_VERSION} to {FORMAT_VERSION}",
            probe.format, probe.format_version
        )));
    }
    let kind = match (probe.format_version, probe.kind) {
        (1, None) => CaptureKind::Scope,
        (1, Some(_)) => {
            return Err(corrupt(
                "version 1 has no `kind` (it came with version 2)".to_string(),
            ));
        }
        (_, Some(kind)) => kind,
        (version, None) => {
            return Err(corrupt(format!(
                "version {version} must say its `kind` (\"scope\" or \"histogram\")"
            )));
        }
    };
    let manifest = match kind {
        CaptureKind::Scope => {
            let m: ScopeManifest =
                json_file::parse_bytes(path, bytes).map_err(CaptureError::Manifest)?;
            check_scope(&m).map_err(corrupt)?;
            Manifest::Scope(m)
        }
        CaptureKind::Histogram => {
            let m: HistogramManifest =
                json_file::parse_bytes(path, bytes).map_err(CaptureError::Manifest)?;
            check_histogram(&m).map_err(corrupt)?;
            Manifest::Histogram(m)
        }
    };
    if let Some(imported) = manifest.imported() {
        check_imported(imported).map_err(corrupt)?;
    }
    Ok(manifest)
}

fn check_scope(manifest: &ScopeManifest) -> Result<(), String> {
    if manifest.complete && manifest.shots.len() as u64 != u64::from(manifest.shots_requested) {
        return Err(format!(
            "says complete with {} of {} shots",
            manifest.shots.len(),
            manifest.shots_requested
        ));
    }
    if manifest.imported.is_none() && (manifest.dialect.is_none() || manifest.settings.is_none()) {
        return Err("a recorded (not imported) capture must have its dialect and settings".into());
    }
    for (i, shot) in manifest.shots.iter().enumerate() {
        let index = i as u32 + 1;
        // Names are fixed by the index: a manifest cannot point outside its folder.
        let (csv, bin) = shot_file_names(index);
        if shot.index != index || shot.csv != csv || shot.bin != bin {
            return Err(format!(
                "shot {} is listed as index {} with files {:?} and {:?}; expected {csv} and {bin}",
                i + 1,
                shot.index,
                shot.csv,
                shot.bin
            ));
        }
        if shot.points == 0 || shot.points > MAX_POINTS {
            return Err(format!("shot {index}: {} points", shot.points));
        }
        if !(shot.dt_s.is_finite() && shot.dt_s > 0.0 && shot.t0_s.is_finite()) {
            return Err(format!(
                "shot {index}: time axis t0_s {} dt_s {} is not usable",
                shot.t0_s, shot.dt_s
            ));
        }
        // Written as 1 / dt_s in shortest round-trip form: anything else was changed.
        if !(shot.sample_rate_hz.is_finite()
            && shot.sample_rate_hz > 0.0
            && (shot.sample_rate_hz * shot.dt_s - 1.0).abs() <= 1e-9)
        {
            return Err(format!(
                "shot {index}: sample_rate_hz {} does not match dt_s {} (1 / dt_s is {})",
                shot.sample_rate_hz,
                shot.dt_s,
                1.0 / shot.dt_s
            ));
        }
        if let Some(dialect) = manifest.dialect
            && formula_dialect(&shot.formula) != Some(dialect)
        {
            return Err(format!(
                "shot {index}: the formula is {}'s, but the capture was recorded in the {} dialect",
                formula_vendor(&shot.formula),
                dialect.name()
            ));
        }
    }
    check_pulsed(manifest)
}

/// A pulsed capture names its rig and each shot the burst that lit it; the firmware's pulse
/// count only grows from shot to shot.
fn check_pulsed(manifest: &ScopeManifest) -> Result<(), String> {
    if manifest.pulser.is_none() {
        return match manifest.shots.iter().find(|s| s.fire.is_some()) {
            Some(shot) => Err(format!(
                "shot {} records a fire but the capture names no pulser",
                shot.index
            )),
            None => Ok(()),
        };
    }
    let mut last = 0;
    for shot in &manifest.shots {
        let Some(fire) = shot.fire else {
            return Err(format!(
                "shot {}: a pulsed capture records the burst of every shot; this one has none",
                shot.index
            ));
        };
        if fire.pulses_fired < last {
            return Err(format!(
                "shot {}: pulses_fired {} is fewer than the {last} of the shot before",
                shot.index, fire.pulses_fired
            ));
        }
        last = fire.pulses_fired;
    }
    Ok(())
}

/// The dialect whose driver writes `formula`; none for the float samples of an import.
fn formula_dialect(formula: &VoltsFormula) -> Option<Dialect> {
    match formula {
        VoltsFormula::Rigol { .. } => Some(Dialect::Rigol),
        VoltsFormula::Keysight { .. } => Some(Dialect::Keysight),
        VoltsFormula::Siglent { .. } => Some(Dialect::Siglent),
        VoltsFormula::Tektronix { .. } => Some(Dialect::Tektronix),
        VoltsFormula::Direct => None,
    }
}

fn formula_vendor(formula: &VoltsFormula) -> &'static str {
    formula_dialect(formula).map_or("direct (an import)", Dialect::name)
}

fn check_histogram(m: &HistogramManifest) -> Result<(), String> {
    if m.bins == 0 || m.bins > MAX_BINS {
        return Err(format!("{} bins (1 to {MAX_BINS})", m.bins));
    }
    if m.zones == 0 || m.zones > MAX_ZONES {
        return Err(format!("{} zones (1 to {MAX_ZONES})", m.zones));
    }
    if let Some([rows, columns]) = m.zone_grid
        && rows.checked_mul(columns) != Some(m.zones)
    {
        return Err(format!(
            "zone_grid {rows} x {columns} does not hold its {} zones",
            m.zones
        ));
    }
    if let BinWidth::Reported { seconds } = m.bin_width
        && !(seconds.is_finite() && seconds > 0.0)
    {
        return Err(format!("bin width {seconds} s is not a positive duration"));
    }
    if let Some(requested) = m.frames_requested
        && m.complete
        && m.frames.len() as u64 != u64::from(requested)
    {
        return Err(format!(
            "says complete with {} of {requested} frames",
            m.frames.len()
        ));
    }
    for (i, frame) in m.frames.iter().enumerate() {
        let index = i as u32 + 1;
        let (csv, raw) = frame_file_names(index);
        let raw_ok = match (&frame.raw, &frame.raw_sha256) {
            (None, None) => true,
            (Some(name), Some(_)) => *name == raw,
            _ => false,
        };
        if frame.index != index || frame.csv != csv || !raw_ok {
            return Err(format!(
                "frame {index} is listed as index {} with files {:?} and {:?}; expected {csv} \
                 (and {raw} with its SHA-256, if any)",
                frame.index, frame.csv, frame.raw
            ));
        }
        if let Some(pose) = &frame.parameters.pose {
            check_pose(pose).map_err(|e| format!("frame {index}: {e}"))?;
        }
        if let Some((name, v)) = frame.parameters.values.iter().find(|(_, v)| !v.is_finite()) {
            return Err(format!("frame {index}: value {name} is {v}"));
        }
        if let Some(r) = frame
            .on_chip
            .iter()
            .find(|r| r.zone == 0 || r.zone as usize > m.zones)
        {
            return Err(format!(
                "frame {index}: an on-chip result for zone {} of {}",
                r.zone, m.zones
            ));
        }
    }
    if let Some(log) = &m.stream_log
        && log.file != STREAM_LOG_FILE
        && log.file != BINARY_STREAM_LOG_FILE
    {
        return Err(format!(
            "the stream log is {:?}; expected {STREAM_LOG_FILE} or {BINARY_STREAM_LOG_FILE}",
            log.file
        ));
    }
    for (i, gap) in m.gaps.iter().enumerate() {
        let index = i as u32 + 1;
        let raw = gap_file_name(index);
        if gap.index != index || gap.raw != raw || gap.after_frame as usize > m.frames.len() {
            return Err(format!(
                "gap {index} is listed as index {} with file {:?} after frame {}; expected {raw} \
                 after at most frame {}",
                gap.index,
                gap.raw,
                gap.after_frame,
                m.frames.len()
            ));
        }
    }
    Ok(())
}

fn check_imported(imported: &Imported) -> Result<(), String> {
    // The copy is read whole to check its SHA-256: no import takes a larger source.
    if imported.source_bytes > crate::import::MAX_SOURCE_BYTES {
        return Err(format!(
            "imported.source_bytes {} is more than any import reads ({})",
            imported.source_bytes,
            crate::import::MAX_SOURCE_BYTES
        ));
    }
    match source_copy_name(&imported.importer) {
        Some(copy) if copy == imported.source_copy => Ok(()),
        Some(copy) => Err(format!(
            "the {} source's copy is {:?}; expected {copy}",
            imported.importer, imported.source_copy
        )),
        None => Err(format!("{:?} is not an importer", imported.importer)),
    }
}

/// Parse a `t_s,value_v` CSV; errors give the line.
pub fn parse_waveform_csv(bytes: &[u8], path: &Path) -> Result<(Vec<f64>, Vec<f32>), CaptureError> {
    let corrupt = |line: usize, problem: String| CaptureError::Corrupt {
        path: path.to_path_buf(),
        problem: format!("line {line}: {problem}"),
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        corrupt(line, "not UTF-8 text".to_string())
    })?;
    let mut lines = text.lines();
    match lines.next() {
        Some("t_s,value_v") => {}
        other => {
            return Err(corrupt(
                1,
                format!("header {:?}, expected \"t_s,value_v\"", other.unwrap_or("")),
            ));
        }
    }
    let mut times = Vec::new();
    let mut values = Vec::new();
    for (i, line) in lines.enumerate() {
        let number = i + 2;
        let Some((t, v)) = line.split_once(',') else {
            return Err(corrupt(number, format!("{line:?} is not two columns")));
        };
        let t: f64 = t
            .parse()
            .map_err(|_| corrupt(number, format!("t_s {t:?} is not a number")))?;
        let v: f32 = v
            .parse()
            .map_err(|_| corrupt(number, format!("value_v {v:?} is not a number")))?;
        times.push(t);
        values.push(v);
    }
    Ok((times, values))
}

/// The bytes of the bundle file `path`, a `what` in messages: a regular file of the bundle's
/// own folder (a symbolic link is refused, not followed, so a bundle cannot reach outside
/// itself), refused unread when larger than `max_bytes`.
fn read(path: &Path, what: &'static str, max_bytes: u64) -> Result<Vec<u8>, CaptureError> {
    crate::files::read_input(path, what, max_bytes, false).map_err(|e| io_or_input(path, e))
}

/// A plain read error stays [`CaptureError::Io`] (a missing file is told apart by its path);
/// what the file is, or its size, is [`CaptureError::Input`].
fn io_or_input(path: &Path, e: InputError) -> CaptureError {
    match e {
        InputError::Read { source, .. } => CaptureError::Io {
            path: path.to_path_buf(),
            action: "reading",
            source,
        },
        other => other.into(),
    }
}

/// The raw sample file of a shot: exactly `points` samples of `width` bytes, its size checked
/// before anything is read (a sparse file of 16 GiB is refused at once, not read).
fn read_raw_samples(path: &Path, points: usize, width: usize) -> Result<Vec<u8>, CaptureError> {
    use std::io::Read;
    let expected = (points as u64).saturating_mul(width as u64);
    let Opened { file, metadata } =
        open_input(path, "raw sample file", false).map_err(|e| io_or_input(path, e))?;
    if metadata.len() != expected {
        return Err(CaptureError::Corrupt {
            path: path.to_path_buf(),
            problem: format!(
                "{} bytes, but {points} points of {width} bytes were recorded",
                metadata.len()
            ),
        });
    }
    let mut raw = Vec::with_capacity(expected as usize);
    file.take(expected.saturating_add(1))
        .read_to_end(&mut raw)
        .map_err(|source| CaptureError::Io {
            path: path.to_path_buf(),
            action: "reading",
            source,
        })?;
    Ok(raw)
}

/// The stream log's first `vouched` bytes against `sha256`, hashed a chunk at a time so memory
/// stays bounded whatever the log's size. The log may run past what capture.json vouches for by
/// the lines appended after it was last written (a crash after an append, before the next
/// capture.json): by at most one raw text's limit; a shorter log, or a longer one, is refused
/// before anything is read.
fn check_stream_log(path: &Path, vouched: u64, sha256: &str) -> Result<(), CaptureError> {
    use sha2::Digest;
    use std::io::Read;
    let Opened { file, metadata } =
        open_input(path, "stream log", false).map_err(|e| io_or_input(path, e))?;
    let size = metadata.len();
    if size < vouched || size - vouched > MAX_RAW_TEXT_BYTES {
        return Err(CaptureError::Corrupt {
            path: path.to_path_buf(),
            problem: format!(
                "{size} bytes, capture.json vouches for {vouched} (and at most {MAX_RAW_TEXT_BYTES} more may follow)"
            ),
        });
    }
    let mut hasher = sha2::Sha256::new();
    let mut reader = file.take(vouched);
    let mut chunk = vec![0u8; 1 << 20];
    let mut read_so_far = 0u64;
    loop {
        let n = reader.read(&mut chunk).map_err(|source| CaptureError::Io {
            path: path.to_path_buf(),
            action: "reading",
            source,
        })?;
        if n == 0 {
            break;
        }
        hasher.update(&chunk[..n]);
        read_so_far += n as u64;
    }
    if read_so_far != vouched {
        return Err(CaptureError::Corrupt {
            path: path.to_path_buf(),
            problem: format!("ended after {read_so_far} bytes, capture.json vouches for {vouched}"),
        });
    }
    let actual = super::hex_string(&hasher.finalize());
    if actual != sha256 {
        return Err(CaptureError::Corrupt {
            path: path.to_path_buf(),
            problem: format!(
                "SHA-256 of the first {vouched} bytes is {actual}, capture.json records {sha256}: the file was changed or damaged"
            ),
        });
    }
    Ok(())
}

/// A raw source file's lines, each within what a reader of the source keeps.
fn check_raw(path: &Path, bytes: &[u8]) -> Result<(), CaptureError> {
    check_raw_lines(bytes).map_err(|problem| CaptureError::Corrupt {
        path: path.to_path_buf(),
        problem,
    })
}

fn check_sha(path: &Path, bytes: &[u8], expected: &str) -> Result<(), CaptureError> {
    let actual = sha256_hex(bytes);
    if actual != expected {
        return Err(CaptureError::Corrupt {
            path: path.to_path_buf(),
            problem: format!(
                "SHA-256 is {actual}, capture.json records {expected}: the file was changed or damaged"
            ),
        });
    }
    Ok(())
}

/// Read and verify the capture in `dir`.
pub fn read_capture(dir: &Path) -> Result<Capture, CaptureError> {
    let manifest_path = dir.join(MANIFEST_FILE);
    let manifest = parse_manifest(
        &read(&manifest_path, "manifest", MAX_MANIFEST_BYTES)?,
        &manifest_path,
    )?;
    if let Some(imported) = manifest.imported() {
        let copy = dir.join(&imported.source_copy);
        // The manifest records the copy's size: nothing past it is read.
        let bytes = read(&copy, "source copy", imported.source_bytes)?;
        check_sha(&copy, &bytes, &imported.source_sha256)?;
    }
    let data = match &manifest {
        Manifest::Scope(m) => CaptureData::Scope(read_shots(dir, &m.shots)?),
        Manifest::Histogram(m) => CaptureData::Histogram(read_frames(dir, m)?),
    };
    let (unlisted_files, temporary_files) = unlisted_files(dir, &manifest)?;
    Ok(Capture {
        dir: dir.to_path_buf(),
        manifest,
        data,
        unlisted_files,
        temporary_files,
    })
}

/// The files in `dir` that `manifest` does not list, sorted: data files not (yet) recorded (a
/// shot written when the capture was killed before its manifest), and apart from them the
/// temporary files a writer left behind ([`crate::files::is_temporary_name`]).
fn unlisted_files(
    dir: &Path,
    manifest: &Manifest,
) -> Result<(Vec<String>, Vec<String>), CaptureError> {
    let mut listed: Vec<String> = vec![MANIFEST_FILE.to_string()];
    if let Some(imported) = manifest.imported() {
        listed.push(imported.source_copy.clone());
    }
    match manifest {
        Manifest::Scope(m) => {
            for shot in &m.shots {
                listed.push(shot.csv.clone());
                listed.push(shot.bin.clone());
            }
        }
        Manifest::Histogram(m) => {
            for frame in &m.frames {
                listed.push(frame.csv.clone());
                listed.extend(frame.raw.clone());
            }
            listed.extend(m.gaps.iter().map(|g| g.raw.clone()));
            // The stream log is listed too: its vouched-for prefix is verified.
            listed.extend(m.stream_log.iter().map(|log| log.file.clone()));
        }
    }
    let entries = std::fs::read_dir(dir).map_err(|source| CaptureError::Io {
        path: dir.to_path_buf(),
        action: "listing the capture folder",
        source,
    })?;
    let (mut unlisted, mut temporary) = (Vec::new(), Vec::new());
    for entry in entries {
        let entry = entry.map_err(|source| CaptureError::Io {
            path: dir.to_path_buf(),
            action: "listing the capture folder",
            source,
        })?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if listed.contains(&name) {
            continue;
        }
        if crate::files::is_temporary_name(&name) {
            temporary.push(name);
        } else {
            unlisted.push(name);
        }
    }
    unlisted.sort();
    temporary.sort();
    Ok((unlisted, temporary))
}

fn read_shots(dir: &Path, records: &[ShotRecord]) -> Result<Vec<Shot>, CaptureError> {
    let mut shots = Vec::with_capacity(records.len());
    for record in records {
        let bin_path = dir.join(&record.bin);
        let width = record.encoding.bytes_per_sample();
        let raw = read_raw_samples(&bin_path, record.points, width)?;
        check_sha(&bin_path, &raw, &record.bin_sha256)?;
        let csv_path = dir.join(&record.csv);
        let csv_limit = 64 + (record.points as u64).saturating_mul(MAX_CSV_ROW_BYTES);
        let csv = read(&csv_path, "waveform CSV", csv_limit)?;
        check_sha(&csv_path, &csv, &record.csv_sha256)?;
        let preamble = Preamble {
            points: record.points,
            encoding: record.encoding,
            t0_s: record.t0_s,
            dt_s: record.dt_s,
            formula: record.formula,
            units: record.units.clone(),
            text: record.preamble.clone(),
        };
        let waveform = Waveform::from_raw(record.channel, &preamble, raw).map_err(|problem| {
            CaptureError::Corrupt {
                path: bin_path.clone(),
                problem,
            }
        })?;
        let (times, values) = parse_waveform_csv(&csv, &csv_path)?;
        if values.len() != waveform.len() {
            return Err(CaptureError::Corrupt {
                path: csv_path,
                problem: format!("{} rows, {} points recorded", values.len(), waveform.len()),
            });
        }
        for (i, (&t, &v)) in times.iter().zip(&values).enumerate() {
            if t != waveform.time_s(i) || v.to_bits() != waveform.volts[i].to_bits() {
                return Err(CaptureError::Corrupt {
                    path: csv_path,
                    problem: format!(
                        "line {}: ({t:e}, {v}) disagrees with the raw bytes ({:e}, {})",
                        i + 2,
                        waveform.time_s(i),
                        waveform.volts[i]
                    ),
                });
            }
        }
        shots.push(Shot {
            record: record.clone(),
            waveform,
        });
    }
    Ok(shots)
}

/// The largest a frame's CSV can be for the manifest's bins and zones: a header of the zones'
/// names, then one row per bin of at most [`MAX_NUMBER_BYTES`] per column.
fn frame_csv_limit(m: &HistogramManifest) -> u64 {
    let columns = m.zones as u64 + 2;
    64 + columns * 16 + (m.bins as u64) * columns * MAX_NUMBER_BYTES
}

fn read_frames(dir: &Path, m: &HistogramManifest) -> Result<HistogramCapture, CaptureError> {
    let mut frames = Vec::with_capacity(m.frames.len());
    for record in &m.frames {
        let csv_path = dir.join(&record.csv);
        let csv = read(&csv_path, "histogram CSV", frame_csv_limit(m))?;
        check_sha(&csv_path, &csv, &record.csv_sha256)?;
        if let (Some(raw), Some(sha)) = (&record.raw, &record.raw_sha256) {
            let raw_path = dir.join(raw);
            let bytes = read(&raw_path, "raw text", MAX_RAW_TEXT_BYTES)?;
            check_sha(&raw_path, &bytes, sha)?;
            check_raw(&raw_path, &bytes)?;
        }
        let (zones, reference) = parse_frame_csv(&csv, &csv_path, m.zones, m.reference, m.bins)?;
        frames.push(HistogramFrame {
            index: record.index,
            acquired_utc: record.acquired_utc.clone(),
            zones,
            reference,
            on_chip: record.on_chip.clone(),
            temperature_c: record.temperature_c,
            parameters: record.parameters.clone(),
        });
    }
    for gap in &m.gaps {
        let path = dir.join(&gap.raw);
        let bytes = read(&path, "raw text", MAX_RAW_TEXT_BYTES)?;
        check_sha(&path, &bytes, &gap.raw_sha256)?;
        check_raw(&path, &bytes)?;
    }
    if let Some(log) = &m.stream_log {
        check_stream_log(&dir.join(&log.file), log.bytes, &log.sha256)?;
    }
    Ok(HistogramCapture {
        sensor_model: m.sensor_model.clone(),
        bin_width: m.bin_width,
        zone_grid: m.zone_grid,
        frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_csv_error_names_the_line() {
        let path = Path::new("w.csv");
        let err = parse_waveform_csv(b"t_s,value_v\n1e-9,0.5\n2e-9,x\n", path).unwrap_err();
        assert!(err.to_string().contains("line 3") && err.to_string().contains("value_v"));
        let err = parse_waveform_csv(b"time,volts\n", path).unwrap_err();
        assert!(err.to_string().contains("line 1"));
        let err = parse_waveform_csv(b"t_s,value_v\n1\xff\n", path).unwrap_err();
        assert!(err.to_string().contains("line 2"), "{err}");
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_the_parsers(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = parse_manifest(&bytes, Path::new("capture.json"));
            let _ = parse_waveform_csv(&bytes, Path::new("w.csv"));
        }

        #[test]
        fn arbitrary_csv_like_text_never_panics(text in "t_s,value_v\n([-0-9.e,]{0,20}\n){0,8}") {
            let _ = parse_waveform_csv(text.as_bytes(), Path::new("w.csv"));
        }
    }
}
