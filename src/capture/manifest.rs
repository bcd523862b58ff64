//! `capture.json` of a scope capture: the typed record written after every shot, with the
//! record of what was simulated when the instrument was a mock ([`Provenance`]), and the header
//! every kind shares (format, version, [`CaptureKind`], where an imported capture came from).

use super::histogram::HistogramManifest;
use crate::device::scope::{Dialect, SampleEncoding, ScopeSettings, VoltsFormula};
use crate::device::scpi::Identity;
use serde::{Deserialize, Serialize};

pub const FORMAT_NAME: &str = "tprf-capture";
/// Version 2 added `kind` (scope or histogram) and imported captures; version 1 (scope only,
/// no `kind`) is still read.
pub const FORMAT_VERSION: u32 = 2;
pub const OLDEST_FORMAT_VERSION: u32 = 1;

/// What a capture holds: scope shots (volts against time) or histogram frames (counts per bin).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaptureKind {
    Scope,
    Histogram,
}

impl CaptureKind {
    pub fn name(self) -> &'static str {
        match self {
            CaptureKind::Scope => "scope",
            CaptureKind::Histogram => "histogram",
        }
    }
}

/// A version-1 bundle has no `kind`: it is a scope capture.
fn scope_kind() -> CaptureKind {
    CaptureKind::Scope
}

/// Where an imported capture came from: the importer and the source file's name and SHA-256
/// (the bundle keeps a copy of the source, `source_copy`, so nothing is lost in the import).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Imported {
    /// `tmf8820-json`, `ams-text`, `sigrok-csv`, `sigrok-sr` or `csv`.
    pub importer: String,
    /// The source file as it was named on the command line.
    pub source: String,
    pub source_sha256: String,
    pub source_bytes: u64,
    /// The copy of the source inside the bundle (`source.<ext>`), checksummed like any data file.
    pub source_copy: String,
}

/// The importers a bundle may name, each with the fixed name of its source's copy (names fixed
/// by the importer, so a manifest cannot point outside its folder).
pub const IMPORTERS: [(&str, &str); 5] = [
    ("tmf8820-json", "source.json"),
    ("ams-text", "source.txt"),
    ("sigrok-csv", "source.csv"),
    ("sigrok-sr", "source.sr"),
    ("csv", "source.csv"),
];

/// The name of `importer`'s source copy, if it is an importer.
pub(crate) fn source_copy_name(importer: &str) -> Option<&'static str> {
    IMPORTERS
        .iter()
        .find(|(name, _)| *name == importer)
        .map(|(_, copy)| *copy)
}

/// `capture.json` of either kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Manifest {
    Scope(ScopeManifest),
    Histogram(HistogramManifest),
}

impl Manifest {
    pub fn kind(&self) -> CaptureKind {
        match self {
            Manifest::Scope(_) => CaptureKind::Scope,
            Manifest::Histogram(_) => CaptureKind::Histogram,
        }
    }
    pub fn format_version(&self) -> u32 {
        match self {
            Manifest::Scope(m) => m.format_version,
            Manifest::Histogram(m) => m.format_version,
        }
    }
    /// True only once every requested shot or frame is on disk.
    pub fn complete(&self) -> bool {
        match self {
            Manifest::Scope(m) => m.complete,
            Manifest::Histogram(m) => m.complete,
        }
    }
    pub fn interruption(&self) -> Option<&str> {
        match self {
            Manifest::Scope(m) => m.interruption.as_deref(),
            Manifest::Histogram(m) => m.interruption.as_deref(),
        }
    }
    pub fn imported(&self) -> Option<&Imported> {
        match self {
            Manifest::Scope(m) => m.imported.as_ref(),
            Manifest::Histogram(m) => m.imported.as_ref(),
        }
    }
    pub fn as_scope(&self) -> Option<&ScopeManifest> {
        match self {
            Manifest::Scope(m) => Some(m),
            Manifest::Histogram(_) => None,
        }
    }
    pub fn as_histogram(&self) -> Option<&HistogramManifest> {
        match self {
            Manifest::Histogram(m) => Some(m),
            Manifest::Scope(_) => None,
        }
    }
}

/// `capture.json` of a scope capture (the whole format in version 1, `kind: "scope"` in 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScopeManifest {
    pub format: String,
    pub format_version: u32,
    #[serde(default = "scope_kind")]
    pub kind: CaptureKind,
    pub tool_version: String,
    /// True only once every requested shot is on disk.
    pub complete: bool,
    /// Why the capture stopped early, when it did.
    pub interruption: Option<String>,
    pub shots_requested: u32,
    pub started_utc: String,
    pub ended_utc: Option<String>,
    pub resource: String,
    pub instrument: Identity,
    /// The instrument's dialect and the settings it was given; absent only in imported
    /// captures, whose source does not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dialect: Option<Dialect>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<ScopeSettings>,
    /// What the capture asked for, when the instrument applied something else (a scale
    /// rounded to its steps): `settings` are then the values read back from the instrument.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub requested_settings: Option<ScopeSettings>,
    /// Entries of the instrument's error queue, read after each shot, oldest first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub instrument_errors: Vec<RecordedError>,
    /// Scene and sensor model, when the instrument was simulated in this process.
    pub simulated: Option<Provenance>,
    /// The source, when the capture was imported rather than recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imported: Option<Imported>,
    /// The rig that fired each shot's light and triggered the scope (`tprf capture --rig`);
    /// each shot then records its burst ([`ShotRecord::fire`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pulser: Option<super::PulserRecord>,
    pub shots: Vec<ShotRecord>,
}

/// What a simulated capture records about where its light came from. The mock scopes fill it
/// in; the capture only keeps it, so these are plain numbers (the models behind them live with
/// the mock).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub scene: String,
    pub scene_sha256: String,
    pub samples_per_pixel: u64,
    /// Seed of the render and of the scope's noise.
    pub render_seed: u64,
    /// The small model's numbers, when it made the signal (bundles before the sensor became
    /// the default always have it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signal_model: Option<SignalModel>,
    /// The sensor whose scope front end made the signal (its preset name or file), when one did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<String>,
    /// The scope's noise model (absent in bundles from before it followed the scale).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scope_noise: Option<ScopeNoise>,
    /// What the simulated rig hid from the user (a cable delay, a gain, a DC offset), when it
    /// was asked to: the truth a comparison's fit should recover.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rig: Option<MockRig>,
}

/// The unknowns of a simulated rig, as a real one has them: the trigger's cable delay, a gain
/// nobody calibrated (detector responsivity, amplifier, attenuator), and a DC offset at the
/// scope input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MockRig {
    /// The light arrives this much later than the scene alone says, seconds.
    pub cable_delay_s: f64,
    /// Factor on the whole signal.
    pub gain: f64,
    /// Added to every sample of the lit channel, volts.
    pub offset_v: f64,
}

/// The numbers of the mock's small front-end model, recorded in captures of simulated scenes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SignalModel {
    /// Energy of one laser pulse, joules (the TPRF is per joule emitted).
    pub pulse_energy_j: f64,
    /// Full width at half maximum of the Gaussian pulse, seconds.
    pub pulse_fwhm_s: f64,
    pub detector_area_m2: f64,
    pub responsivity_a_per_w: f64,
    pub transimpedance_ohm: f64,
    /// -3 dB bandwidth of the one-pole low-pass standing for amplifier and scope input.
    pub bandwidth_hz: f64,
}

/// The noise of a scope's input and ADC, referred to its input, per acquisition: a fraction
/// of a division (the front end's noise scales with its attenuator and gain setting) in
/// quadrature with a floor (the amplifier's own noise, seen at the most sensitive scales).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScopeNoise {
    pub divisions_rms: f64,
    pub floor_v_rms: f64,
}

/// An instrument error and the shot after which the queue held it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedError {
    /// The shot (1-based) whose acquisition the error was read after; the first shot's
    /// drain also holds any error the settings raised.
    pub after_shot: u32,
    pub code: i32,
    /// The queue's entry as the instrument sent it (`-222,"Data out of range"`).
    pub message: String,
}

/// One shot: its files, their checksums, and how to read the raw bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShotRecord {
    pub index: u32,
    pub acquired_utc: String,
    pub channel: u8,
    pub points: usize,
    /// Time of sample 0 relative to the trigger, sample interval, and its inverse.
    pub t0_s: f64,
    pub dt_s: f64,
    pub sample_rate_hz: f64,
    pub units: String,
    pub encoding: SampleEncoding,
    /// The vendor formula and scale factors that turn the raw codes into `units`.
    pub formula: VoltsFormula,
    /// The preamble exactly as the instrument sent it (for an import, the source's own
    /// description of the channel: a sigrok session's metadata, a CSV's header).
    pub preamble: String,
    /// The channel's name in an imported source (sigrok's `CH1`, a CSV column's header).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel_name: Option<String>,
    /// The rig's burst that lit this shot, in a pulsed capture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fire: Option<super::FireRecord>,
    pub csv: String,
    pub csv_sha256: String,
    pub bin: String,
    pub bin_sha256: String,
}

/// The data file names of shot `index` (1-based).
pub(crate) fn shot_file_names(index: u32) -> (String, String) {
    (
        format!("waveform-{index:04}.csv"),
        format!("waveform-{index:04}.bin"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_provenance_from_before_the_sensor_default_still_reads() {
        // As bundles recorded it when the small model, with its fixed noise, was the default.
        let old = r#"{"scene":"scenes/plane.json (built in)","scene_sha256":"ab","samples_per_pixel":16384,
            "render_seed":1,"signal_model":{"pulse_energy_j":1e-6,"pulse_fwhm_s":1e-9,
            "detector_area_m2":1e-6,"responsivity_a_per_w":0.5,"transimpedance_ohm":1e4,
            "bandwidth_hz":3.5e8,"noise_v_rms":0.002,"seed":1}}"#;
        let p: Provenance = serde_json::from_str(old).unwrap();
        assert_eq!(p.signal_model.map(|m| m.pulse_fwhm_s), Some(1e-9));
        assert_eq!((p.sensor, p.scope_noise, p.rig), (None, None, None));
    }
}
