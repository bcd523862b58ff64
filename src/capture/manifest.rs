//! `capture.json`: the typed record of a capture, written after every shot, with the record of
//! what was simulated when the instrument was a mock ([`Provenance`]).

use crate::device::scope::{Dialect, SampleEncoding, ScopeSettings, VoltsFormula};
use crate::device::scpi::Identity;
use serde::{Deserialize, Serialize};

pub const FORMAT_NAME: &str = "tprf-capture";
pub const FORMAT_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format: String,
    pub format_version: u32,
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
    pub dialect: Dialect,
    pub settings: ScopeSettings,
    /// Scene and sensor model, when the instrument was simulated in this process.
    pub simulated: Option<Provenance>,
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
    /// The preamble exactly as the instrument sent it.
    pub preamble: String,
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
