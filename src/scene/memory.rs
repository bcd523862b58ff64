//! The memory a result needs, checked against the limit on raw counts before anything of that
//! size is allocated, and the most bounce layers a result may carry.

use super::error::SceneError;
use super::model::Scene;
use crate::tprf::Tprf;
use crate::units::format_bytes;
use std::path::Path;

/// Most bounce layers a result may carry; deeper light still counts, in the "beyond" layer.
pub const MAX_BOUNCE_LAYERS: usize = 1000;

/// Refuse a render whose result would not fit in `limit_bytes`; says how much it would need.
pub fn check_memory(
    scene: &Scene,
    file: &Path,
    max_bounces: usize,
    limit_bytes: u64,
) -> Result<(), SceneError> {
    memory_fits(
        file,
        scene.eye.axis.count as u128,
        scene.eye.layout.count() as u128,
        max_bounces,
        limit_bytes,
    )
}

/// The memory check on raw counts, so it can run before anything of that size is allocated.
pub(super) fn memory_fits(
    file: &Path,
    bins: u128,
    pixels: u128,
    max_bounces: usize,
    limit_bytes: u64,
) -> Result<(), SceneError> {
    let layers = max_bounces.min(MAX_BOUNCE_LAYERS + 1) + 2;
    let needed = Tprf::bytes_needed(bins, pixels, layers - 2);
    if max_bounces > MAX_BOUNCE_LAYERS {
        return Err(SceneError::TooManyLayers {
            file: file.to_path_buf(),
            requested: max_bounces,
            max: MAX_BOUNCE_LAYERS,
        });
    }
    if needed > limit_bytes as u128 {
        return Err(SceneError::TooLarge {
            file: file.to_path_buf(),
            needed: format_bytes(needed.min(u64::MAX as u128) as u64),
            limit: format_bytes(limit_bytes),
            bins: bins.to_string(),
            pixels: pixels.to_string(),
            layers,
        });
    }
    Ok(())
}
