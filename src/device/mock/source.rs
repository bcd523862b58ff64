//! Where a mock scope's light comes from: a scene rendered once into an [`AnalogSignal`].

use super::signal::{AnalogSignal, SignalModel};
use crate::render::{Method, RenderSettings, render};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `scenes/plane.json`, built in so the mock runs from any directory.
pub const DEFAULT_SCENE_JSON: &str = include_str!("../../../scenes/plane.json");
pub const DEFAULT_SCENE_NAME: &str = "scenes/plane.json (built in)";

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
}

impl From<crate::scene::SceneError> for SourceError {
    fn from(e: crate::scene::SceneError) -> Self {
        SourceError::Scene(Box::new(e))
    }
}

/// What a simulated capture records about where its light came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub scene: String,
    pub scene_sha256: String,
    pub samples_per_pixel: u64,
    pub render_seed: u64,
    pub signal_model: SignalModel,
    /// The sensor whose scope front end made the signal (its preset name or file), when one
    /// did; then `signal_model` gives only the mock's noise and seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<String>,
}

/// A rendered scene and the signal it makes at the scope input.
#[derive(Debug, Clone)]
pub struct MockSource {
    pub signal: AnalogSignal,
    pub provenance: Provenance,
}

impl MockSource {
    /// Render the scene in `file`, or the built-in plane when `None`.
    pub fn from_scene(file: Option<&Path>, model: SignalModel) -> Result<MockSource, SourceError> {
        Self::from_scene_with_sensor(file, model, None)
    }

    /// The same, with the front end of `sensor` (a scope readout) when given.
    pub fn from_scene_with_sensor(
        file: Option<&Path>,
        model: SignalModel,
        sensor: Option<&crate::sensor::preset::LoadedSensor>,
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
            seed: model.seed,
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
        let signal = match sensor {
            Some(loaded) => {
                AnalogSignal::from_sensor(start_s, width_s, &mean, &loaded.sensor, model)?
            }
            None => AnalogSignal::from_tprf(start_s, width_s, &mean, model),
        };
        Ok(MockSource {
            signal,
            provenance: Provenance {
                scene: name,
                scene_sha256: scene.sha256.clone(),
                samples_per_pixel: MOCK_SAMPLES_PER_PIXEL,
                render_seed: model.seed,
                signal_model: model,
                sensor: sensor.map(|l| l.source.clone()),
            },
        })
    }
}
