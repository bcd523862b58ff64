//! A small deterministic stream of uniforms in [0, 1) for the geometry tests' random scenes and
//! rays (a 64-bit LCG's top 53 bits: reproducible, no dependency, quality ample for fixtures).

/// The stream that starts from `seed`.
pub(super) fn uniforms(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64) / (1u64 << 53) as f64
    }
}
