//! Where a mock scope's light comes from: a scene rendered once, through a front end, into an
//! [`AnalogSignal`], and the record of what was simulated.
//!
//! The default front end is the sensor model's `scope-photodiode` preset; the mock's small
//! [`SignalModel`] stays for tests that check its one-line closed form.

use super::hardware::SCOPE_NOISE;
use super::signal::AnalogSignal;
use crate::capture::{MockRig, Provenance, SignalModel};
use crate::render::{Method, RenderSettings, render};
use crate::sensor::preset::LoadedSensor;
use std::path::Path;

/// `scenes/plane.json`, built in so the mock runs from any directory.
pub const DEFAULT_SCENE_JSON: &str = include_str!("../../scenes/plane.json");
pub const DEFAULT_SCENE_NAME: &str = "scenes/plane.json (built in)";

/// The sensor whose scope front end the mock uses unless told otherwise.
pub const DEFAULT_SENSOR: &str = "scope-photodiode";

/// Eye paths per pixel for the mock's render: enough for a smooth pulse shape, fast to compute.
pub const MOCK_SAMPLES_PER_PIXEL: u64 = 16_384;

#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error(transparent)]
    Scene(Box<crate::scene::SceneError>),
    #[error("rendering the mock's scene: {0}")]
    Render(#[from] crate::render::RenderError),
    #[error("the mock's sensor: {0}")]
    Sensor(#[from] crate::sensor::SensorError),
    #[error("the mock's sensor: {0}")]
    Preset(#[from] crate::sensor::preset::PresetError),
}

impl From<crate::scene::SceneError> for SourceError {
    fn from(e: crate::scene::SceneError) -> Self {
        SourceError::Scene(Box::new(e))
    }
}

/// What turns the rendered light into volts at the scope input.
#[derive(Debug, Clone)]
pub enum FrontEnd {
    /// A sensor with a scope readout (a preset such as `scope-photodiode`, or a file).
    Sensor(Box<LoadedSensor>),
    /// The mock's small model, for its closed form.
    Small(SignalModel),
}

impl FrontEnd {
    /// The `scope-photodiode` preset.
    pub fn default_sensor() -> Result<FrontEnd, SourceError> {
        Ok(FrontEnd::Sensor(Box::new(crate::sensor::load_sensor(
            DEFAULT_SENSOR,
        )?)))
    }
}

/// A rendered scene and the signal it makes at the scope input.
#[derive(Debug, Clone)]
pub struct MockSource {
    pub signal: AnalogSignal,
    pub provenance: Provenance,
    /// Seed of every shot's noise.
    pub seed: u64,
}

impl MockSource {
    /// Render the scene in `file` (the built-in plane when `None`) through the default
    /// front end, the `scope-photodiode` sensor.
    pub fn from_scene(file: Option<&Path>, seed: u64) -> Result<MockSource, SourceError> {
        Self::render(file, &FrontEnd::default_sensor()?, seed)
    }

    /// Render the scene in `file` (the built-in plane when `None`) through `front`.
    pub fn render(
        file: Option<&Path>,
        front: &FrontEnd,
        seed: u64,
    ) -> Result<MockSource, SourceError> {
        let (scene, name) = match file {
            Some(path) => (crate::scene::load(path)?, path.display().to_string()),
            None => (
                crate::scene::parse(Path::new(DEFAULT_SCENE_NAME), DEFAULT_SCENE_JSON)?,
                DEFAULT_SCENE_NAME.to_string(),
            ),
        };
        let settings = RenderSettings {
            samples: MOCK_SAMPLES_PER_PIXEL,
            seed,
            ..RenderSettings::default()
        };
        let (tprf, _) = render(&scene, Method::Path, &settings, &|_| {})?;
        // A photodiode sums its pixels; the mean over pixels keeps the value per unit area.
        let pixels = tprf.pixels.count().max(1);
        let bins = tprf.axis.count;
        let mean: Vec<f64> = (0..bins)
            .map(|b| (0..pixels).map(|p| tprf.total[p * bins + b]).sum::<f64>() / pixels as f64)
            .collect();
        let (start_s, width_s) = (tprf.axis.start_s(), tprf.axis.width_s());
        let (signal, signal_model, sensor) = match front {
            FrontEnd::Sensor(loaded) => (
                AnalogSignal::from_sensor(start_s, width_s, &mean, &loaded.sensor)?,
                None,
                Some(loaded.source.clone()),
            ),
            FrontEnd::Small(model) => (
                AnalogSignal::from_tprf(start_s, width_s, &mean, *model),
                Some(*model),
                None,
            ),
        };
        Ok(MockSource {
            signal,
            provenance: Provenance {
                scene: name,
                scene_sha256: scene.sha256.clone(),
                samples_per_pixel: MOCK_SAMPLES_PER_PIXEL,
                render_seed: seed,
                signal_model,
                sensor,
                scope_noise: Some(SCOPE_NOISE),
                rig: None,
            },
            seed,
        })
    }

    /// The source as a rig with unknowns delivers it (see [`MockRig`]); the provenance keeps
    /// them, as the truth a comparison can be checked against.
    pub fn with_rig(self, rig: MockRig) -> MockSource {
        let mut provenance = self.provenance;
        provenance.rig = Some(rig);
        MockSource {
            signal: self.signal.through_rig(&rig),
            provenance,
            seed: self.seed,
        }
    }
}
