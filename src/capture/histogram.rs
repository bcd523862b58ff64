//! The histogram kind of capture: `capture.json`'s typed record of a time-correlated sensor's
//! frames (counts per bin per zone, the optical reference, the chip's own results, the scene
//! parameters each frame was taken at), and the same frames in memory once read and verified.

use super::manifest::{CaptureKind, Imported};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How long one bin is: as the source reported it, or not known (the TMF882x reports none;
/// about 91-93 ps in its short-range mode, which is for a calibration to say, not a guess).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BinWidth {
    Reported { seconds: f64 },
    Uncalibrated,
}

/// One result of the sensor's own processing: a target's distance and confidence in a zone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnChipResult {
    /// 1-based zone, in the order of the frame's zone histograms.
    pub zone: u32,
    /// 1 for the nearest target the chip reports in that zone, 2 for the next.
    pub target: u32,
    pub distance_m: f64,
    /// The chip's confidence, in its own scale (0-255 on the TMF882x).
    pub confidence: f64,
}

/// What the sensor says about a frame besides its results (the TMF882x's `#Obj` header and the
/// robot-rig JSON's `distances` entry).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChipFrameInfo {
    pub i2c_address: u32,
    pub measurement_number: u64,
    pub valid_results: u32,
    /// The sensor's system tick at the measurement.
    pub tick: u64,
}

/// The scene parameters a frame was taken at: a sensor pose and/or named values.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordParameters {
    /// Sensor-to-world, row-major (`pose[row][col]`): the sensor looks along the +z column,
    /// the translation is column 3, as robot arms report it. Checked rigid when read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<[[f64; 4]; 4]>,
    /// Named values such as `distance_m` (the plane's distance in the TMF8820 sweep).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub values: BTreeMap<String, f64>,
}

/// One frame as `capture.json` lists it: its data files and everything that is not a count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRecord {
    pub index: u32,
    pub acquired_utc: Option<String>,
    /// The source's own time stamp, as it wrote it (its unit is the source's; the robot-rig
    /// JSON's `time_captured`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_time: Option<f64>,
    /// Where the frame is in its source: the record number (JSON) or first line (text), 1-based.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_position: Option<String>,
    pub temperature_c: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chip: Option<ChipFrameInfo>,
    pub on_chip: Vec<OnChipResult>,
    pub parameters: RecordParameters,
    /// `bin,reference,zone_1..` rows of counts.
    pub csv: String,
    pub csv_sha256: String,
    /// The source's lines that made this frame, exactly as received, when it had lines.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw_sha256: Option<String>,
}

/// A stretch of the source that did not make a frame (a frame with a missing, repeated or
/// malformed line, or a stream that started mid-frame), with its lines kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GapRecord {
    pub index: u32,
    /// Frames written before the gap.
    pub after_frame: u32,
    /// Where it is in the source (first and last line, 1-based).
    pub source_position: String,
    pub problem: String,
    pub raw: String,
    pub raw_sha256: String,
}

/// `capture.json` of a histogram capture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistogramManifest {
    pub format: String,
    pub format_version: u32,
    pub kind: CaptureKind,
    pub tool_version: String,
    /// True once every requested frame (or, for an import, the whole source) is on disk.
    pub complete: bool,
    pub interruption: Option<String>,
    /// Frames asked for, when a count was asked for (a live capture); `None` for an import.
    pub frames_requested: Option<u32>,
    pub started_utc: String,
    pub ended_utc: Option<String>,
    /// The device, or the importer and source file.
    pub resource: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imported: Option<Imported>,
    /// The sensor, by the name of its preset (`tmf8820`).
    pub sensor_model: String,
    pub bins: usize,
    pub bin_width: BinWidth,
    /// Zones per frame, and their rows and columns when they form a grid.
    pub zones: usize,
    pub zone_grid: Option<[usize; 2]>,
    /// Whether every frame has the optical reference channel.
    pub reference: bool,
    pub frames: Vec<FrameRecord>,
    pub gaps: Vec<GapRecord>,
    /// A live capture from a line stream: every byte the device sent, in arrival order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stream_log: Option<StreamLog>,
}

/// The whole byte stream of a live capture (`stream.raw.txt`), appended as it arrives: its
/// first `bytes` bytes are what this `capture.json` vouches for (a crash may leave more).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamLog {
    pub file: String,
    pub bytes: u64,
    /// SHA-256 of the first `bytes` bytes.
    pub sha256: String,
}

/// The name of a live capture's stream log.
pub const STREAM_LOG_FILE: &str = "stream.raw.txt";
/// The name of the stream log of a binary stream (tprf's own rig protocol).
pub const BINARY_STREAM_LOG_FILE: &str = "stream.raw.bin";

/// A frame in memory: counts, reference and results, as `tprf compare` reads them.
#[derive(Debug, Clone, PartialEq)]
pub struct HistogramFrame {
    pub index: u32,
    pub acquired_utc: Option<String>,
    /// `[zone][bin]` counts.
    pub zones: Vec<Vec<f64>>,
    pub reference: Option<Vec<f64>>,
    pub on_chip: Vec<OnChipResult>,
    pub temperature_c: Option<f64>,
    pub parameters: RecordParameters,
}

/// A histogram capture's frames, every file verified.
#[derive(Debug, Clone, PartialEq)]
pub struct HistogramCapture {
    pub sensor_model: String,
    pub bin_width: BinWidth,
    /// Rows and columns of zones.
    pub zone_grid: Option<[usize; 2]>,
    pub frames: Vec<HistogramFrame>,
}

/// The data file names of frame `index` (1-based): counts, raw source lines.
pub(crate) fn frame_file_names(index: u32) -> (String, String) {
    (
        format!("histogram-{index:04}.csv"),
        format!("histogram-{index:04}.raw.txt"),
    )
}

/// The file of gap `index`'s raw lines (1-based).
pub(crate) fn gap_file_name(index: u32) -> String {
    format!("gap-{index:04}.raw.txt")
}

/// Most bins and zones a histogram capture may declare: beyond any sensor (the TMF882x has
/// 128 bins and up to 18 zones), small enough that a hostile manifest cannot exhaust memory.
pub const MAX_BINS: usize = 65_536;
pub const MAX_ZONES: usize = 4_096;

/// How far a pose's rotation may be from orthonormal (entries of RᵀR - I, and det R - 1): well
/// above the rounding of a robot's reported pose, far below any real shear or scale.
pub const POSE_TOLERANCE: f64 = 1e-6;

/// Refuse a pose that is not a rigid motion (rotation and translation); the message says which
/// entries are wrong.
pub fn check_pose(pose: &[[f64; 4]; 4]) -> Result<(), String> {
    for (r, row) in pose.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            if !v.is_finite() {
                return Err(format!("pose[{r}][{c}] is {v}, not a finite number"));
            }
        }
    }
    if pose[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(format!(
            "pose's last row is {:?}, expected [0, 0, 0, 1] (a rigid motion)",
            pose[3]
        ));
    }
    for i in 0..3 {
        for j in 0..3 {
            let dot: f64 = (0..3).map(|k| pose[k][i] * pose[k][j]).sum();
            let expected = if i == j { 1.0 } else { 0.0 };
            if (dot - expected).abs() > POSE_TOLERANCE {
                return Err(format!(
                    "pose's rotation is not orthonormal: columns {i} and {j} have dot product {dot}, \
                     expected {expected} (within {POSE_TOLERANCE}); a scale or shear is not a sensor pose"
                ));
            }
        }
    }
    let m = |r: usize, c: usize| pose[r][c];
    let det = m(0, 0) * (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1))
        - m(0, 1) * (m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0))
        + m(0, 2) * (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0));
    if (det - 1.0).abs() > POSE_TOLERANCE {
        return Err(format!(
            "pose's rotation has determinant {det}, expected 1: a mirror image is not a sensor pose"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDENTITY: [[f64; 4]; 4] = [
        [1.0, 0.0, 0.0, 0.5],
        [0.0, 1.0, 0.0, -0.2],
        [0.0, 0.0, 1.0, 0.3],
        [0.0, 0.0, 0.0, 1.0],
    ];

    #[test]
    fn rigid_poses_pass_and_others_are_named() {
        assert_eq!(check_pose(&IDENTITY), Ok(()));
        // A rotation of 90 degrees about z.
        let mut turned = IDENTITY;
        turned[0][..3].copy_from_slice(&[0.0, -1.0, 0.0]);
        turned[1][..3].copy_from_slice(&[1.0, 0.0, 0.0]);
        assert_eq!(check_pose(&turned), Ok(()));
        let mut scaled = IDENTITY;
        scaled[0][0] = 2.0;
        assert!(check_pose(&scaled).unwrap_err().contains("not orthonormal"));
        let mut mirrored = IDENTITY;
        mirrored[2][2] = -1.0;
        assert!(
            check_pose(&mirrored)
                .unwrap_err()
                .contains("determinant -1")
        );
        let mut projective = IDENTITY;
        projective[3][2] = 0.1;
        assert!(check_pose(&projective).unwrap_err().contains("last row"));
        let mut nan = IDENTITY;
        nan[1][3] = f64::NAN;
        assert!(check_pose(&nan).unwrap_err().contains("pose[1][3]"));
    }

    #[test]
    fn bin_width_reads_as_written() {
        let reported: BinWidth =
            serde_json::from_str(r#"{"reported":{"seconds":9.2e-11}}"#).unwrap();
        assert_eq!(reported, BinWidth::Reported { seconds: 9.2e-11 });
        let unknown: BinWidth = serde_json::from_str(r#""uncalibrated""#).unwrap();
        assert_eq!(unknown, BinWidth::Uncalibrated);
    }
}
