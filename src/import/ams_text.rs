//! `tprf import ams-text`: a log of the ams TMF882x Arduino driver's serial text stream, into a
//! histogram capture. The line format is in `docs/instruments.md`: per frame thirty
//! `#Raw,<addr>,<subpacket>,d0..d127` lines (the byte slices of 10 channels x 128 bins of 24-bit
//! counts) and one `#Obj` line of the chip's results.
//!
//! The parser ([`AmsParser`]) reads one line at a time and does no I/O, so a log file
//! ([`parse`]) and a live serial port (`crate::stream::tmf882x_text`) go through the same code.
//! It resynchronises when the log starts mid-frame,
//! and a frame with a missing, repeated or malformed line is refused whole and kept as a gap
//! (its lines and the reason), never merged into a neighbour. Lines that are neither `#Raw` nor
//! `#Obj` between frames (the driver's other prints) are skipped and counted. Fields are
//! numbered from 0, the `#Raw` or `#Obj` tag itself, as in `docs/instruments.md`.

use super::{ImportError, imported};
use crate::capture::{
    BinWidth, ChipFrameInfo, FrameSource, HistogramFrame, HistogramHeader, HistogramSummary,
    HistogramWriter, OnChipResult, RecordParameters,
};
use std::path::Path;

pub const IMPORTER: &str = "ams-text";
/// Channel 0 is the optical reference, channels 1-9 the zones of the 3x3 mode.
pub const CHANNELS: usize = 10;
pub const BINS: usize = 128;
/// Three byte slices (low, middle, high) of every channel.
pub const SUBPACKETS: usize = 3 * CHANNELS;
const RAW_FIELDS: usize = 3 + BINS;
pub const OBJ_FIELDS: usize = 78;
/// Longer than any line of the stream (an `#Obj` line of 78 numbers is under 1 kB): a longer
/// line is kept cut to this many bytes and fails its frame, in a log file as on a live stream.
pub const MAX_LINE_BYTES: usize = 4096;
/// How much of a field that is not a number an error quotes.
const QUOTED_FIELD_BYTES: usize = 40;
/// Fields 6..24 hold (distance mm, confidence) of the first target of zones 1-9, fields
/// 42..60 those of the second target (3x3 mode).
const FIRST_TARGETS: usize = 6;
const SECOND_TARGETS: usize = 42;

/// A complete frame, with the source lines that made it.
#[derive(Debug, Clone, PartialEq)]
pub struct AmsFrame {
    pub frame: HistogramFrame,
    pub chip: ChipFrameInfo,
    pub first_line: usize,
    pub raw: String,
}

/// Lines that made no frame, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct AmsGap {
    pub first_line: usize,
    pub last_line: usize,
    pub problem: String,
    pub raw: String,
}

/// Frames and gaps in the order they came.
#[derive(Debug, Clone, PartialEq)]
pub enum Piece {
    Frame(AmsFrame),
    Gap(AmsGap),
}

#[derive(Debug, Clone, PartialEq)]
pub struct AmsLog {
    pub pieces: Vec<Piece>,
    /// Lines between frames that are neither `#Raw` nor `#Obj`, skipped.
    pub skipped_lines: usize,
}

impl AmsLog {
    pub fn frames(&self) -> impl Iterator<Item = &AmsFrame> {
        self.pieces.iter().filter_map(|p| match p {
            Piece::Frame(f) => Some(f),
            Piece::Gap(_) => None,
        })
    }
    pub fn gaps(&self) -> impl Iterator<Item = &AmsGap> {
        self.pieces.iter().filter_map(|p| match p {
            Piece::Gap(g) => Some(g),
            Piece::Frame(_) => None,
        })
    }
}

/// One `#Raw` line: I2C address, sub-packet, 128 byte values.
struct RawLine {
    address: u32,
    subpacket: usize,
    bytes: Vec<u32>,
}

/// One `#Obj` line.
struct ObjLine {
    chip: ChipFrameInfo,
    temperature_c: f64,
    on_chip: Vec<OnChipResult>,
}

fn number<T: std::str::FromStr>(fields: &[&str], i: usize, name: &str) -> Result<T, String> {
    let f = fields[i].trim();
    f.parse().map_err(|_| {
        let mut end = f.len().min(QUOTED_FIELD_BYTES);
        while !f.is_char_boundary(end) {
            end -= 1;
        }
        let more = if end < f.len() { "..." } else { "" };
        format!(
            "field {i} ({name}) {:?}{more} is not a whole number",
            &f[..end]
        )
    })
}

fn parse_raw(line: &str) -> Result<RawLine, String> {
    let fields: Vec<&str> = line.split(',').collect();
    if fields.len() != RAW_FIELDS {
        return Err(format!(
            "#Raw line has {} fields, expected {RAW_FIELDS}",
            fields.len()
        ));
    }
    let address = number(&fields, 1, "I2C address")?;
    let subpacket: usize = number(&fields, 2, "sub-packet")?;
    if subpacket >= SUBPACKETS {
        return Err(format!(
            "field 2 (sub-packet) {subpacket} is not 0 to {}",
            SUBPACKETS - 1
        ));
    }
    let mut bytes = Vec::with_capacity(BINS);
    for i in 3..RAW_FIELDS {
        let v: u32 = number(&fields, i, &format!("d{}", i - 3))?;
        if v > 255 {
            return Err(format!("field {i} (d{}) {v} is not a byte", i - 3));
        }
        bytes.push(v);
    }
    Ok(RawLine {
        address,
        subpacket,
        bytes,
    })
}

fn parse_obj(line: &str) -> Result<ObjLine, String> {
    let fields: Vec<&str> = line.split(',').collect();
    if fields.len() != OBJ_FIELDS {
        return Err(format!(
            "#Obj line has {} fields, expected {OBJ_FIELDS}",
            fields.len()
        ));
    }
    let chip = ChipFrameInfo {
        i2c_address: number(&fields, 1, "I2C address")?,
        measurement_number: number(&fields, 2, "measurement number")?,
        valid_results: number(&fields, 4, "number of valid results")?,
        tick: number(&fields, 5, "tick")?,
    };
    let temperature: i64 = number(&fields, 3, "temperature")?;
    let mut on_chip = Vec::with_capacity(2 * (CHANNELS - 1));
    for (target, start) in [(1, FIRST_TARGETS), (2, SECOND_TARGETS)] {
        for zone in 0..CHANNELS - 1 {
            let at = start + 2 * zone;
            let distance_mm: u32 = number(&fields, at, "distance mm")?;
            let confidence: u32 = number(&fields, at + 1, "confidence")?;
            on_chip.push(OnChipResult {
                zone: zone as u32 + 1,
                target,
                distance_m: f64::from(distance_mm) / 1000.0,
                confidence: f64::from(confidence),
            });
        }
    }
    // Every other field must be a number too, even where the 3x3 mode leaves it unused.
    for i in FIRST_TARGETS..OBJ_FIELDS {
        number::<i64>(&fields, i, "result")?;
    }
    Ok(ObjLine {
        chip,
        temperature_c: temperature as f64,
        on_chip,
    })
}

/// The lines of a frame being gathered, and the first thing wrong with them, if any.
struct Pending {
    first_line: usize,
    last_line: usize,
    raw: String,
    slices: Vec<Option<RawLine>>,
    problem: Option<String>,
    /// Sub-packet 29 seen: only the `#Obj` line may follow.
    closed: bool,
}

impl Pending {
    fn new(line: usize) -> Pending {
        Pending {
            first_line: line,
            last_line: line,
            raw: String::new(),
            slices: (0..SUBPACKETS).map(|_| None).collect(),
            problem: None,
            closed: false,
        }
    }

    fn push_text(&mut self, number: usize, text: &str) {
        self.last_line = number;
        self.raw.push_str(text);
        self.raw.push('\n');
    }

    fn fail(&mut self, problem: String) {
        self.problem.get_or_insert(problem);
    }

    fn into_gap(self, problem: Option<String>) -> AmsGap {
        AmsGap {
            first_line: self.first_line,
            last_line: self.last_line,
            problem: self.problem.or(problem).unwrap_or_default(),
            raw: self.raw,
        }
    }

    /// The frame, if every sub-packet is there exactly once from one address; else the gap.
    fn finish(mut self, obj: ObjLine) -> Piece {
        if self.problem.is_none()
            && let Some(missing) = self.slices.iter().position(Option::is_none)
        {
            self.fail(format!("sub-packet {missing} is missing"));
        }
        if self.problem.is_none()
            && let Some(other) = self
                .slices
                .iter()
                .flatten()
                .find(|s| s.address != obj.chip.i2c_address)
        {
            let problem = format!(
                "sub-packet {} is from I2C address {}, the #Obj line from {}",
                other.subpacket, other.address, obj.chip.i2c_address
            );
            self.fail(problem);
        }
        if self.problem.is_some() {
            return Piece::Gap(self.into_gap(None));
        }
        let mut counts = vec![vec![0f64; BINS]; CHANNELS];
        for slice in self.slices.iter().flatten() {
            let (channel, shift) = (slice.subpacket % CHANNELS, 8 * (slice.subpacket / CHANNELS));
            for (bin, &b) in slice.bytes.iter().enumerate() {
                counts[channel][bin] += f64::from(b << shift);
            }
        }
        let reference = counts.remove(0);
        Piece::Frame(AmsFrame {
            frame: HistogramFrame {
                index: 0,
                acquired_utc: None,
                zones: counts,
                reference: Some(reference),
                on_chip: obj.on_chip,
                temperature_c: Some(obj.temperature_c),
                parameters: RecordParameters::default(),
            },
            chip: obj.chip,
            first_line: self.first_line,
            raw: self.raw,
        })
    }
}

/// The text stream read one line at a time, as a log is read from a file or a serial port
/// delivers it: every line goes through [`AmsParser::push_line`], which hands back a frame or a
/// gap when a line completes one. [`parse`] and the live capture (`crate::stream`) both read
/// the format through this one parser.
#[derive(Default)]
pub struct AmsParser {
    /// Lines pushed so far (the number of the last one, 1-based).
    line: usize,
    pending: Option<Pending>,
    /// Until the first frame boundary (a sub-packet 0 or an #Obj line), lines belong to a frame
    /// whose start was missed.
    synced: bool,
    skipped_lines: usize,
}

impl AmsParser {
    pub fn new() -> AmsParser {
        AmsParser::default()
    }

    /// Lines between frames that were neither `#Raw` nor `#Obj`, skipped.
    pub fn skipped_lines(&self) -> usize {
        self.skipped_lines
    }

    /// Lines pushed so far.
    pub fn lines(&self) -> usize {
        self.line
    }

    /// Read one line (without its `\n`; a trailing `\r` is dropped). Returns the frame or gap
    /// the line completes, if it completes one.
    pub fn push_line(&mut self, line: &[u8]) -> Option<Piece> {
        self.line += 1;
        let number = self.line;
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        let length = line.len();
        let line = &line[..length.min(MAX_LINE_BYTES)];
        let text = String::from_utf8_lossy(line);
        let is_raw = line.starts_with(b"#Raw,");
        let is_obj = line.starts_with(b"#Obj,");
        if !is_raw && !is_obj {
            match &mut self.pending {
                Some(p) if !line.is_empty() => {
                    p.push_text(number, &text);
                    p.fail(format!("line {number} is neither #Raw nor #Obj"));
                }
                _ => self.skipped_lines += usize::from(!line.is_empty()),
            }
            return None;
        }
        let parsed_text = if length > MAX_LINE_BYTES {
            Err(format!(
                "{length} bytes long; a line of the text stream is at most {MAX_LINE_BYTES} (its first {MAX_LINE_BYTES} kept)"
            ))
        } else {
            std::str::from_utf8(line).map_err(|_| "not ASCII text".to_string())
        };
        if is_raw {
            let raw = parsed_text.and_then(parse_raw);
            let starts_frame = matches!(&raw, Ok(r) if r.subpacket == 0);
            let mut done = None;
            if starts_frame {
                self.synced = true;
                if let Some(p) = self.pending.take() {
                    let problem = if p.closed {
                        "no #Obj line closes the frame".to_string()
                    } else {
                        "the frame ends before its sub-packets are complete".to_string()
                    };
                    done = Some(Piece::Gap(p.into_gap(Some(problem))));
                }
            }
            let synced = self.synced;
            let p = self.pending.get_or_insert_with(|| {
                let mut p = Pending::new(number);
                if !synced {
                    p.fail("the log starts mid-frame".to_string());
                }
                p
            });
            p.push_text(number, &text);
            match raw {
                Err(e) => p.fail(format!("line {number}: {e}")),
                Ok(r) if p.closed => p.fail(format!(
                    "line {number}: sub-packet {} after sub-packet 29 closed the frame",
                    r.subpacket
                )),
                Ok(r) if p.slices[r.subpacket].is_some() => p.fail(format!(
                    "line {number}: sub-packet {} repeated",
                    r.subpacket
                )),
                Ok(r) => {
                    let sub = r.subpacket;
                    p.closed = sub == SUBPACKETS - 1;
                    p.slices[sub] = Some(r);
                }
            }
            done
        } else {
            let obj = parsed_text.and_then(parse_obj);
            let synced = self.synced;
            let mut p = self.pending.take().unwrap_or_else(|| {
                let mut p = Pending::new(number);
                p.fail(if synced {
                    "an #Obj line without its #Raw lines".to_string()
                } else {
                    "the log starts mid-frame".to_string()
                });
                p
            });
            p.push_text(number, &text);
            self.synced = true;
            Some(match obj {
                Err(e) => {
                    p.fail(format!("line {number}: {e}"));
                    Piece::Gap(p.into_gap(None))
                }
                Ok(obj) => p.finish(obj),
            })
        }
    }

    /// The source ended: the frame being gathered, if any, is a gap; `why` says how it ended
    /// ("the log ends mid-frame").
    pub fn end(&mut self, why: &str) -> Option<Piece> {
        self.pending
            .take()
            .map(|p| Piece::Gap(p.into_gap(Some(why.to_string()))))
    }
}

/// Parse a log of the text stream. Never fails: what is not a frame is a gap.
pub fn parse(bytes: &[u8]) -> AmsLog {
    let mut parser = AmsParser::new();
    let mut pieces: Vec<Piece> = bytes
        .split(|&b| b == b'\n')
        .filter_map(|line| parser.push_line(line))
        .collect();
    pieces.extend(parser.end("the log ends mid-frame"));
    AmsLog {
        pieces,
        skipped_lines: parser.skipped_lines,
    }
}

/// Import `source` into a new bundle at `dir`. Refused when the log holds no complete frame.
pub fn import(
    source: &Path,
    dir: &Path,
    bin_width: BinWidth,
) -> Result<(HistogramSummary, AmsLog), ImportError> {
    let bytes = super::read_source(source)?;
    let log = parse(&bytes);
    if log.frames().next().is_none() {
        let why = log
            .gaps()
            .next()
            .map(|g| {
                format!(
                    "; the first gap, lines {}-{}: {}",
                    g.first_line, g.last_line, g.problem
                )
            })
            .unwrap_or_default();
        return Err(ImportError::at(
            source,
            "the whole log",
            format!("no complete frame (30 #Raw lines and an #Obj line){why}"),
        ));
    }
    let header = HistogramHeader {
        resource: format!("import:{IMPORTER}:{}", source.display()),
        sensor_model: "tmf8820".to_string(),
        bins: BINS,
        bin_width,
        zones: CHANNELS - 1,
        zone_grid: Some([3, 3]),
        reference: true,
        frames_requested: None,
    };
    let mut writer =
        HistogramWriter::create(dir, header, Some((imported(IMPORTER, source), &bytes)))?;
    for piece in &log.pieces {
        match piece {
            Piece::Frame(f) => writer.add_frame(
                &f.frame,
                FrameSource {
                    chip: Some(f.chip),
                    source_time: None,
                    source_position: Some(format!("line {}", f.first_line)),
                    raw: Some(f.raw.clone()),
                },
            )?,
            Piece::Gap(g) => writer.add_gap(
                format!("lines {}-{}", g.first_line, g.last_line),
                g.problem.clone(),
                &g.raw,
            )?,
        }
    }
    Ok((writer.finish()?, log))
}

/// The text stream of one frame, as the driver prints it (for tests and the mock rig): counts
/// must be below 2^24.
pub fn encode_frame(
    address: u32,
    reference: &[f64],
    zones: &[Vec<f64>],
    obj_fields: &[u64; OBJ_FIELDS - 1],
) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    for sub in 0..SUBPACKETS {
        let (channel, shift) = (sub % CHANNELS, 8 * (sub / CHANNELS));
        let counts = if channel == 0 {
            reference
        } else {
            &zones[channel - 1]
        };
        let _ = write!(out, "#Raw,{address},{sub}");
        for &c in counts {
            let _ = write!(out, ",{}", (c as u32 >> shift) & 0xff);
        }
        out.push('\n');
    }
    out.push_str("#Obj");
    for f in obj_fields {
        let _ = write!(out, ",{f}");
    }
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn obj_fields() -> [u64; OBJ_FIELDS - 1] {
        let mut f = [0u64; OBJ_FIELDS - 1];
        f[0] = 65; // address
        f[1] = 7; // measurement number
        f[2] = 25; // temperature
        f[5] = 240; // zone 1 first target, mm
        f[6] = 255; // its confidence
        f
    }

    #[test]
    fn an_encoded_frame_parses_back_with_24_bit_counts() {
        let reference: Vec<f64> = (0..BINS).map(|b| (b * 70_001) as f64).collect();
        let zones: Vec<Vec<f64>> = (0..9)
            .map(|z| {
                (0..BINS)
                    .map(|b| ((z + 1) * 131_071 + b) as f64 % 16_777_216.0)
                    .collect()
            })
            .collect();
        let text = encode_frame(65, &reference, &zones, &obj_fields());
        let log = parse(text.as_bytes());
        let frames: Vec<_> = log.frames().collect();
        assert_eq!(frames.len(), 1, "{:?}", log.gaps().collect::<Vec<_>>());
        assert_eq!(frames[0].frame.zones, zones);
        assert_eq!(frames[0].frame.reference.as_deref(), Some(&reference[..]));
        assert_eq!(frames[0].frame.temperature_c, Some(25.0));
        assert_eq!(frames[0].frame.on_chip[0].distance_m, 0.24);
        assert_eq!(frames[0].chip.measurement_number, 7);
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            let _ = parse(&bytes);
        }

        #[test]
        fn garbled_protocol_lines_never_panic(text in "((#Raw|#Obj),[0-9,x]{0,40}\n|\n){0,40}") {
            let _ = parse(text.as_bytes());
        }
    }
}
