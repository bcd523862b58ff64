//! A simulated ams TMF882x rig's text stream (`tprf mock-rig --text`): a scene rendered once
//! through a histogram sensor (the `tmf8820` preset by default) into each zone's expected
//! histogram, and for every frame a fresh shot-noise draw of it, printed as the ams Arduino
//! driver prints a frame (30 `#Raw` lines and one `#Obj` line, through
//! [`ams_text::encode_frame`]). Frame `n` is a pure function of (scene, sensor, seed, n), so a
//! test can rebuild exactly what the rig sent.
//!
//! The reference channel (channel 0) is the sensor's own sampled light envelope, which for the
//! `tmf8820` preset is the mean optical reference histogram of the real records; the `#Obj`
//! line's distances are the mock's own estimate (each zone's peak against the reference's
//! peak), not the chip's algorithm.

use super::source::{MOCK_SAMPLES_PER_PIXEL, SourceError};
use crate::import::ams_text::{self, BINS, CHANNELS, OBJ_FIELDS};
use crate::random::{SampleRng, poisson};
use crate::render::{Method, RenderSettings, render};
use crate::sensor::SensorError;
use crate::sensor::pipeline::Readout;
use crate::sensor::preset::{LightFile, LoadedSensor};
use std::path::Path;

/// `scenes/tmf8820-plane.json`, built in so the mock runs from any directory.
pub const DEFAULT_SCENE_JSON: &str = include_str!("../../scenes/tmf8820-plane.json");
pub const DEFAULT_SCENE_NAME: &str = "scenes/tmf8820-plane.json (built in)";
/// The sensor whose histograms the rig reports unless told otherwise.
pub const DEFAULT_SENSOR: &str = "tmf8820";
/// The TMF882x's I2C address (0x41), as the driver prints it.
pub const I2C_ADDRESS: u32 = 0x41;
/// Lines the driver prints per frame.
pub const LINES_PER_FRAME: usize = ams_text::SUBPACKETS + 1;
/// The largest count a 24-bit bin holds.
const MAX_COUNT: f64 = 16_777_215.0;
/// What the mock reports as the chip's temperature, degrees C.
const TEMPERATURE_C: u64 = 25;
const SPEED_OF_LIGHT_M_PER_S: f64 = 299_792_458.0;

/// One frame as the rig sends it.
#[derive(Debug, Clone, PartialEq)]
pub struct TextFrame {
    /// The `#Obj` line's measurement number (the frame's number, from 1).
    pub number: u64,
    pub reference: Vec<f64>,
    /// Zones 1-9, 128 counts each.
    pub zones: Vec<Vec<f64>>,
    /// Fields 1..78 of the `#Obj` line.
    pub obj: [u64; OBJ_FIELDS - 1],
}

/// The rendered scene's expected histograms and what every frame is drawn from.
#[derive(Debug, Clone)]
pub struct TextRig {
    /// Expected counts of the reference channel and of each zone.
    pub reference: Vec<f64>,
    pub zones: Vec<Vec<f64>>,
    pub seed: u64,
    pub scene: String,
    pub scene_sha256: String,
    pub sensor: String,
    /// Microseconds between frames, for the `#Obj` tick.
    pub tick_per_frame: u64,
    distances_mm: Vec<u64>,
}

impl TextRig {
    /// Render the scene in `file` (the built-in `scenes/tmf8820-plane.json` when `None`)
    /// through `sensor`, which must be a histogram sensor of 128 bins with a sampled light
    /// envelope of 128 values and the scene must have its 9 zones.
    pub fn render(
        file: Option<&Path>,
        sensor: &LoadedSensor,
        seed: u64,
    ) -> Result<TextRig, SourceError> {
        let (scene, name) = match file {
            Some(path) => (crate::scene::load(path)?, path.display().to_string()),
            None => (
                crate::scene::parse(Path::new(DEFAULT_SCENE_NAME), DEFAULT_SCENE_JSON)?,
                DEFAULT_SCENE_NAME.to_string(),
            ),
        };
        let bin_width_s = match &sensor.sensor.readout {
            Readout::Histogram {
                bins, bin_width_s, ..
            } if *bins == BINS => *bin_width_s,
            _ => {
                return Err(SourceError::Sensor(SensorError::invalid(
                    "readout",
                    format!(
                        "the text rig prints 128-bin histograms: {} needs a histogram readout of 128 bins",
                        sensor.source
                    ),
                )));
            }
        };
        let reference = match &sensor.file.light {
            LightFile::Sampled { values, .. } if values.len() == BINS => values.clone(),
            _ => {
                return Err(SourceError::Sensor(SensorError::invalid(
                    "light",
                    format!(
                        "the text rig's reference channel is the sensor's sampled light of 128 \
                         values (one per bin), which {} does not have",
                        sensor.source
                    ),
                )));
            }
        };
        let zones_wanted = CHANNELS - 1;
        if scene.eye.layout.count() != zones_wanted {
            return Err(SourceError::Sensor(SensorError::invalid(
                "scene",
                format!(
                    "{name} has {} pixels; the TMF882x text stream carries {zones_wanted} zones \
                     (a 3 x 3 zones field of view, as in scenes/tmf8820-plane.json)",
                    scene.eye.layout.count()
                ),
            )));
        }
        let settings = RenderSettings {
            samples: MOCK_SAMPLES_PER_PIXEL,
            seed,
            ..RenderSettings::default()
        };
        let (tprf, _) = render(&scene, Method::Path, &settings, &|_| {})?;
        let zones = sensor.sensor.sense(&tprf)?.expected;
        let reference_peak = peak_bin(&reference);
        let metres_per_bin = bin_width_s * SPEED_OF_LIGHT_M_PER_S / 2.0;
        let distances_mm = zones
            .iter()
            .map(|z| ((peak_bin(z) - reference_peak) * metres_per_bin * 1000.0).max(0.0) as u64)
            .collect();
        Ok(TextRig {
            reference,
            zones,
            seed,
            scene: name,
            scene_sha256: scene.sha256.clone(),
            sensor: sensor.source.clone(),
            tick_per_frame: 100_000,
            distances_mm,
        })
    }

    /// Frame `number`: every bin a Poisson draw of its expected count, keyed by (seed, frame,
    /// channel and bin), capped at 24 bits.
    pub fn frame(&self, number: u64) -> TextFrame {
        let draw = |channel: usize, expected: &[f64]| -> Vec<f64> {
            expected
                .iter()
                .enumerate()
                .map(|(bin, &mean)| {
                    let index = (channel * BINS + bin) as u64;
                    let mut rng = SampleRng::new(self.seed, number, index);
                    poisson(&mut rng, mean).min(MAX_COUNT)
                })
                .collect()
        };
        let reference = draw(0, &self.reference);
        let zones: Vec<Vec<f64>> = self
            .zones
            .iter()
            .enumerate()
            .map(|(z, expected)| draw(z + 1, expected))
            .collect();
        let mut obj = [0u64; OBJ_FIELDS - 1];
        // obj[i] is field i + 1 (field 0 is the `#Obj` tag).
        obj[0] = u64::from(I2C_ADDRESS);
        obj[1] = number;
        obj[2] = TEMPERATURE_C;
        obj[3] = self.distances_mm.len() as u64;
        obj[4] = number.wrapping_mul(self.tick_per_frame);
        for (zone, &mm) in self.distances_mm.iter().enumerate() {
            obj[5 + 2 * zone] = mm;
            obj[6 + 2 * zone] = 255;
        }
        TextFrame {
            number,
            reference,
            zones,
            obj,
        }
    }

    /// Frame `number` as the driver prints it: 31 lines, each without its newline.
    pub fn lines(&self, number: u64) -> Vec<Vec<u8>> {
        let f = self.frame(number);
        let text = ams_text::encode_frame(I2C_ADDRESS, &f.reference, &f.zones, &f.obj);
        text.lines().map(|l| l.as_bytes().to_vec()).collect()
    }
}

/// Where a histogram peaks, with a parabola through the three bins around its largest.
fn peak_bin(counts: &[f64]) -> f64 {
    let Some((i, _)) = counts.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) else {
        return 0.0;
    };
    if i == 0 || i + 1 >= counts.len() {
        return i as f64;
    }
    let (a, b, c) = (counts[i - 1], counts[i], counts[i + 1]);
    let curvature = a - 2.0 * b + c;
    if curvature >= 0.0 {
        return i as f64;
    }
    i as f64 + 0.5 * (a - c) / curvature
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::import::ams_text::{Piece, parse};

    fn rig() -> TextRig {
        let sensor = crate::sensor::load_sensor(DEFAULT_SENSOR).unwrap();
        TextRig::render(None, &sensor, 3).unwrap()
    }

    #[test]
    fn a_frame_reads_back_through_the_importers_parser_bit_identical() {
        let rig = rig();
        let mut text = Vec::new();
        for line in rig.lines(7) {
            text.extend_from_slice(&line);
            text.push(b'\n');
        }
        let log = parse(&text);
        let [Piece::Frame(f)] = &log.pieces[..] else {
            panic!("{:?}", log.gaps().collect::<Vec<_>>())
        };
        let sent = rig.frame(7);
        assert_eq!(f.frame.zones, sent.zones);
        assert_eq!(f.frame.reference.as_deref(), Some(&sent.reference[..]));
        assert_eq!(f.chip.measurement_number, 7);
        // The plane is 0.2 m below: the mock's own distance estimate lands near it.
        let d = f.frame.on_chip[4].distance_m;
        assert!((0.1..0.35).contains(&d), "centre zone {d} m");
    }

    #[test]
    fn frames_differ_by_their_noise_and_carry_light() {
        let rig = rig();
        let (a, b) = (rig.frame(1), rig.frame(2));
        assert_ne!(a.zones, b.zones);
        assert_eq!(rig.frame(1), a);
        let peak = a.zones[4].iter().cloned().fold(0.0, f64::max);
        assert!(peak > 100.0, "centre zone peak {peak} counts");
    }

    #[test]
    fn a_scene_without_nine_zones_is_refused_by_name() {
        let sensor = crate::sensor::load_sensor(DEFAULT_SENSOR).unwrap();
        let err = TextRig::render(
            Some(Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/scenes/plane.json"
            ))),
            &sensor,
            1,
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("plane.json") && err.contains("9 zones"),
            "{err}"
        );
    }
}
