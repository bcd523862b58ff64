//! Sensor files: the JSON a user copies and edits, the embedded presets (`--sensor tmf8820`), and
//! their conversion to a [`Sensor`] with errors that name the file, line, column and field.

use super::SensorError;
use super::analog::{Adc, LowPass};
use super::cw::CwDemodulation;
use super::light::{LightEnvelope, SampledEnvelope};
use super::pipeline::{NoiseSettings, Readout, Sensor};
use super::sensitivity::{Sensitivity, Waveform};
use crate::json_file::{self, JsonError, JsonKind, LoadError};
use crate::tprf::TimeAxis;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The presets shipped inside the binary, by name; the same files live in `sensors/`.
const PRESETS: [(&str, &str); 4] = [
    (
        "scope-photodiode",
        include_str!("../../sensors/scope-photodiode.json"),
    ),
    ("tmf8820", include_str!("../../sensors/tmf8820.json")),
    ("cw-tof", include_str!("../../sensors/cw-tof.json")),
    ("gated", include_str!("../../sensors/gated.json")),
];

pub fn preset_names() -> Vec<&'static str> {
    PRESETS.iter().map(|(n, _)| *n).collect()
}

/// The text of an embedded preset.
pub fn preset_text(name: &str) -> Option<&'static str> {
    PRESETS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

#[derive(Debug, thiserror::Error)]
pub enum PresetError {
    /// The file cannot be read or is far too large to be a sensor file.
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error("`{name}` is neither a sensor file nor a preset; presets: {known}")]
    Unknown { name: String, known: String },
    /// Not JSON, or a field of the wrong type, unknown or missing: located in the file.
    #[error(transparent)]
    Json(#[from] JsonError),
    #[error("{file}: at `{path}`: {source}")]
    Invalid {
        file: PathBuf,
        path: String,
        source: SensorError,
    },
    #[error("{file}: at `{path}`: envelope file {envelope}: {message}")]
    EnvelopeFile {
        file: PathBuf,
        path: String,
        envelope: PathBuf,
        message: String,
    },
}

// ---- the file format (see sensors/README.md) ----

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorFile {
    pub description: String,
    #[serde(default)]
    pub notes: Vec<String>,
    pub light: LightFile,
    pub pulse_energy_j: f64,
    pub wavelength_m: f64,
    pub quantum_efficiency: f64,
    pub aperture_m2: f64,
    #[serde(default = "one")]
    pub cycles: f64,
    #[serde(default)]
    pub jitter_fwhm_s: Option<f64>,
    #[serde(default)]
    pub ambient_electrons_per_s: f64,
    #[serde(default)]
    pub dark_counts_per_s: f64,
    pub readout: ReadoutFile,
    #[serde(default)]
    pub noise: NoiseFile,
    /// Zone fields of view, radians (the TMF8820's zone_spec.json), for forward models.
    #[serde(default)]
    pub zones: Vec<ZoneFile>,
    /// How the calibration numbers in the readout were obtained.
    #[serde(default)]
    pub calibration: Option<CalibrationFile>,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "snake_case")]
pub enum LightFile {
    Impulse {
        #[serde(default)]
        delay_s: f64,
    },
    Gaussian {
        #[serde(default)]
        center_s: f64,
        fwhm_s: f64,
    },
    Rect {
        #[serde(default)]
        start_s: f64,
        width_s: f64,
    },
    ExpGaussian {
        #[serde(default)]
        center_s: f64,
        fwhm_s: f64,
        tau_s: f64,
    },
    /// Inline samples, or `file`: a text file of one value per line (relative to the sensor file).
    Sampled {
        #[serde(default)]
        start_s: f64,
        width_s: f64,
        #[serde(default)]
        values: Vec<f64>,
        #[serde(default)]
        file: Option<PathBuf>,
    },
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "type", rename_all = "snake_case")]
pub enum ReadoutFile {
    Histogram {
        #[serde(default)]
        start_s: f64,
        bin_width_s: f64,
        bins: usize,
        #[serde(default)]
        zero_offset_bins: Vec<f64>,
        #[serde(default)]
        pile_up: bool,
        #[serde(default)]
        afterpulse_probability: f64,
        #[serde(default)]
        afterpulse_tau_s: f64,
    },
    Gates {
        gates: Vec<GateFile>,
    },
    Sampled {
        start_s: f64,
        width_s: f64,
        weights: Vec<f64>,
    },
    Cw {
        frequency_hz: f64,
        phase_steps: usize,
        waveform: WaveformFile,
    },
    Scope {
        #[serde(default)]
        start_s: f64,
        sample_rate_hz: f64,
        samples: usize,
        transimpedance_ohm: f64,
        bandwidth_hz: f64,
        filter_order: usize,
        adc_bits: u32,
        adc_full_scale_v: f64,
        adc_offset_v: f64,
    },
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GateFile {
    pub name: String,
    pub open_s: f64,
    pub rise_s: f64,
    pub flat_s: f64,
    pub fall_s: f64,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WaveformFile {
    Sine,
    Square,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseFile {
    #[serde(default = "yes")]
    pub shot: bool,
    #[serde(default)]
    pub awgn: f64,
    #[serde(default = "one_u64")]
    pub shots: u64,
    #[serde(default)]
    pub seed: u64,
}

impl Default for NoiseFile {
    fn default() -> Self {
        NoiseFile {
            shot: true,
            awgn: 0.0,
            shots: 1,
            seed: 0,
        }
    }
}

fn yes() -> bool {
    true
}
fn one_u64() -> u64 {
    1
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneFile {
    /// Angular extent left-right and down-up from the optical axis, radians.
    pub x_rad: [f64; 2],
    pub y_rad: [f64; 2],
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    pub method: String,
    pub bin_width_s: f64,
    pub zero_offset_bins: Vec<f64>,
}

/// A parsed sensor file with where it came from (for messages and for the output's record).
#[derive(Debug, Clone)]
pub struct LoadedSensor {
    pub sensor: Sensor,
    pub file: SensorFile,
    /// The preset name or the file path.
    pub source: String,
    /// The file's text, written into outputs so a measurement records the settings used.
    pub text: String,
}

/// What a sensor file is called in messages, and a size far beyond any real one.
const SENSOR_FILE: JsonKind = JsonKind {
    what: "sensor file",
    max_bytes: 1 << 30,
};

/// Load `name_or_path`: an existing file, else an embedded preset of that name.
pub fn load_sensor(name_or_path: &str) -> Result<LoadedSensor, PresetError> {
    let path = Path::new(name_or_path);
    if path.exists() {
        let text = json_file::read_text(path, &SENSOR_FILE)?;
        return parse_sensor(path, &text, path.parent());
    }
    match preset_text(name_or_path) {
        Some(text) => {
            let label = PathBuf::from(format!("<preset {name_or_path}>"));
            let mut loaded = parse_sensor(&label, text, None)?;
            loaded.source = name_or_path.to_string();
            Ok(loaded)
        }
        None => Err(PresetError::Unknown {
            name: name_or_path.to_string(),
            known: preset_names().join(", "),
        }),
    }
}

/// Parse a sensor file's text; `base` resolves relative envelope files (None: refuse them).
pub fn parse_sensor(
    file: &Path,
    text: &str,
    base: Option<&Path>,
) -> Result<LoadedSensor, PresetError> {
    let sensor_file: SensorFile = json_file::parse(file, text)?;
    let sensor = build(&sensor_file, file, base)?;
    Ok(LoadedSensor {
        sensor,
        file: sensor_file,
        source: file.display().to_string(),
        text: text.to_string(),
    })
}

fn invalid(file: &Path, path: &str) -> impl Fn(SensorError) -> PresetError {
    let file = file.to_path_buf();
    let path = path.to_string();
    move |source| PresetError::Invalid {
        file: file.clone(),
        path: path.clone(),
        source,
    }
}

fn positive(value: f64, what: &str) -> Result<f64, SensorError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(SensorError::invalid(
            what,
            format!("must be a positive finite number, got {value}"),
        ))
    }
}

fn non_negative(value: f64, what: &str) -> Result<f64, SensorError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(SensorError::invalid(
            what,
            format!("must be finite and not negative, got {value}"),
        ))
    }
}

/// Read an envelope file: one number per line; blank lines and `#` comments skipped.
fn read_values(file: &Path, json_path: &str, envelope: &Path) -> Result<Vec<f64>, PresetError> {
    let fail = |message: String| PresetError::EnvelopeFile {
        file: file.to_path_buf(),
        path: json_path.to_string(),
        envelope: envelope.to_path_buf(),
        message,
    };
    // Regular files only, and bounded: a sampled envelope is thousands of lines, not gigabytes.
    let bytes = crate::files::read_input(envelope, "envelope file", 1 << 28, true)
        .map_err(|e| fail(e.problem()))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        fail(format!("not UTF-8 text (byte {at})"))
    })?;
    let mut values = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let v: f64 = line
            .parse()
            .map_err(|_| fail(format!("line {}: `{line}` is not a number", n + 1)))?;
        values.push(v);
    }
    Ok(values)
}

fn build(f: &SensorFile, file: &Path, base: Option<&Path>) -> Result<Sensor, PresetError> {
    let light = match &f.light {
        LightFile::Impulse { delay_s } => LightEnvelope::Impulse { delay_s: *delay_s },
        LightFile::Gaussian { center_s, fwhm_s } => LightEnvelope::Gaussian {
            center_s: *center_s,
            fwhm_s: *fwhm_s,
        },
        LightFile::Rect { start_s, width_s } => LightEnvelope::Rect {
            start_s: *start_s,
            width_s: *width_s,
        },
        LightFile::ExpGaussian {
            center_s,
            fwhm_s,
            tau_s,
        } => LightEnvelope::ExpGaussian {
            center_s: *center_s,
            fwhm_s: *fwhm_s,
            tau_s: *tau_s,
        },
        LightFile::Sampled {
            start_s,
            width_s,
            values,
            file: envelope_file,
        } => {
            let values = match (envelope_file, values.is_empty()) {
                (Some(p), true) => {
                    let Some(base) = base else {
                        return Err(PresetError::EnvelopeFile {
                            file: file.to_path_buf(),
                            path: "light.file".into(),
                            envelope: p.clone(),
                            message: "an embedded preset cannot refer to files".into(),
                        });
                    };
                    read_values(file, "light.file", &base.join(p))?
                }
                (None, false) => values.clone(),
                _ => {
                    return Err(invalid(file, "light")(SensorError::invalid(
                        "sampled light",
                        "give exactly one of `values` and `file`".into(),
                    )));
                }
            };
            LightEnvelope::Sampled(
                SampledEnvelope::new(*start_s, *width_s, &values)
                    .map_err(invalid(file, "light.values"))?,
            )
        }
    }
    .validated()
    .map_err(invalid(file, "light"))?;
    let check = |v: f64, path: &str, nonneg: bool| -> Result<f64, PresetError> {
        if nonneg {
            non_negative(v, path)
        } else {
            positive(v, path)
        }
        .map_err(invalid(file, path))
    };
    check(f.pulse_energy_j, "pulse_energy_j", false)?;
    check(f.wavelength_m, "wavelength_m", false)?;
    check(f.quantum_efficiency, "quantum_efficiency", true)?;
    check(f.aperture_m2, "aperture_m2", false)?;
    check(f.cycles, "cycles", false)?;
    check(f.ambient_electrons_per_s, "ambient_electrons_per_s", true)?;
    check(f.dark_counts_per_s, "dark_counts_per_s", true)?;
    check(f.noise.awgn, "noise.awgn", true)?;
    let jitter = match f.jitter_fwhm_s {
        Some(fwhm) => Some(LightEnvelope::Gaussian {
            center_s: 0.0,
            fwhm_s: check(fwhm, "jitter_fwhm_s", false)?,
        }),
        None => None,
    };
    let readout = match &f.readout {
        ReadoutFile::Histogram {
            start_s,
            bin_width_s,
            bins,
            zero_offset_bins,
            pile_up,
            afterpulse_probability,
            afterpulse_tau_s,
        } => {
            check(*bin_width_s, "readout.bin_width_s", false)?;
            check(
                *afterpulse_probability,
                "readout.afterpulse_probability",
                true,
            )?;
            check(*afterpulse_tau_s, "readout.afterpulse_tau_s", true)?;
            if *bins == 0 || *bins > 10_000_000 {
                return Err(invalid(file, "readout.bins")(SensorError::invalid(
                    "bins",
                    format!("must be 1 to 10^7, got {bins}"),
                )));
            }
            if !start_s.is_finite() || zero_offset_bins.iter().any(|z| !z.is_finite()) {
                return Err(invalid(file, "readout")(SensorError::invalid(
                    "start_s and zero_offset_bins",
                    "must be finite".into(),
                )));
            }
            Readout::Histogram {
                start_s: *start_s,
                bin_width_s: *bin_width_s,
                bins: *bins,
                zero_offset_bins: zero_offset_bins.clone(),
                pile_up: *pile_up,
                afterpulse_probability: *afterpulse_probability,
                afterpulse_tau_s: *afterpulse_tau_s,
            }
        }
        ReadoutFile::Gates { gates } => {
            let mut envelopes = Vec::new();
            for (i, g) in gates.iter().enumerate() {
                envelopes.push(
                    Sensitivity::Gate {
                        open_s: g.open_s,
                        rise_s: g.rise_s,
                        flat_s: g.flat_s,
                        fall_s: g.fall_s,
                    }
                    .validated()
                    .map_err(invalid(file, &format!("readout.gates[{i}]")))?,
                );
            }
            Readout::Envelopes {
                names: gates.iter().map(|g| g.name.clone()).collect(),
                envelopes,
            }
        }
        ReadoutFile::Sampled {
            start_s,
            width_s,
            weights,
        } => {
            check(*width_s, "readout.width_s", false)?;
            let s = Sensitivity::Sampled {
                grid: TimeAxis::from_seconds(*start_s, *width_s, weights.len()),
                weights: weights.clone(),
            }
            .validated()
            .map_err(invalid(file, "readout"))?;
            Readout::Envelopes {
                names: vec!["sampled".into()],
                envelopes: vec![s],
            }
        }
        ReadoutFile::Cw {
            frequency_hz,
            phase_steps,
            waveform,
        } => {
            check(*frequency_hz, "readout.frequency_hz", false)?;
            if !(3..=64).contains(phase_steps) {
                return Err(invalid(file, "readout.phase_steps")(SensorError::invalid(
                    "phase_steps",
                    format!("need 3 to 64 steps to find a phase, got {phase_steps}"),
                )));
            }
            Readout::Cw(CwDemodulation {
                frequency_hz: *frequency_hz,
                phase_steps: *phase_steps,
                waveform: match waveform {
                    WaveformFile::Sine => Waveform::Sine,
                    WaveformFile::Square => Waveform::Square,
                },
            })
        }
        ReadoutFile::Scope {
            start_s,
            sample_rate_hz,
            samples,
            transimpedance_ohm,
            bandwidth_hz,
            filter_order,
            adc_bits,
            adc_full_scale_v,
            adc_offset_v,
        } => {
            check(*sample_rate_hz, "readout.sample_rate_hz", false)?;
            check(*transimpedance_ohm, "readout.transimpedance_ohm", false)?;
            check(*bandwidth_hz, "readout.bandwidth_hz", false)?;
            if !(1..=16).contains(filter_order) {
                return Err(invalid(file, "readout.filter_order")(SensorError::invalid(
                    "filter_order",
                    format!("must be 1 to 16, got {filter_order}"),
                )));
            }
            if *samples == 0 || *samples > 10_000_000 || !start_s.is_finite() {
                return Err(invalid(file, "readout.samples")(SensorError::invalid(
                    "samples",
                    format!("must be 1 to 10^7 (and start_s finite), got {samples}"),
                )));
            }
            Readout::Scope {
                start_s: *start_s,
                sample_interval_s: 1.0 / sample_rate_hz,
                samples: *samples,
                transimpedance_ohm: *transimpedance_ohm,
                lowpass: LowPass {
                    bandwidth_hz: *bandwidth_hz,
                    order: *filter_order,
                },
                adc: Adc {
                    bits: *adc_bits,
                    full_scale_v: *adc_full_scale_v,
                    offset_v: *adc_offset_v,
                }
                .validated()
                .map_err(invalid(file, "readout"))?,
            }
        }
    };
    Ok(Sensor {
        description: f.description.clone(),
        light,
        jitter,
        pulse_energy_j: f.pulse_energy_j,
        wavelength_m: f.wavelength_m,
        quantum_efficiency: f.quantum_efficiency,
        aperture_m2: f.aperture_m2,
        cycles: f.cycles,
        ambient_electrons_per_s: f.ambient_electrons_per_s,
        dark_counts_per_s: f.dark_counts_per_s,
        readout,
        noise: NoiseSettings {
            shot: f.noise.shot,
            awgn: f.noise.awgn,
            shots: f.noise.shots.max(1),
            seed: f.noise.seed,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_embedded_preset_loads() {
        for name in preset_names() {
            let loaded = load_sensor(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(loaded.source, name);
        }
    }

    #[test]
    fn an_unknown_field_is_reported_with_its_place() {
        let text = r#"{ "description": "x", "light": { "type": "impulse", "dleay_s": 0 } }"#;
        let err = parse_sensor(Path::new("s.json"), text, None)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("s.json:1:"), "{err}");
        assert!(err.contains("light") && err.contains("dleay_s"), "{err}");
    }

    #[test]
    fn a_bad_value_names_its_field() {
        let text = preset_text("gated")
            .unwrap()
            .replace("\"quantum_efficiency\": 0.3", "\"quantum_efficiency\": -1");
        let err = parse_sensor(Path::new("g.json"), &text, None)
            .unwrap_err()
            .to_string();
        assert!(err.contains("quantum_efficiency"), "{err}");
    }

    #[test]
    fn an_unknown_name_lists_the_presets() {
        let err = load_sensor("no-such-sensor").unwrap_err().to_string();
        assert!(err.contains("tmf8820") && err.contains("cw-tof"), "{err}");
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        for text in ["", "{", "[1,2]", "\u{0}\u{ff}", "{\"description\": 5}"] {
            assert!(parse_sensor(Path::new("x"), text, None).is_err());
        }
    }
}
