//! Energy to expected photo-electrons: photon energy h c / lambda, times quantum efficiency.

/// Planck constant, J s (exact by the SI definition).
pub const PLANCK_J_S: f64 = 6.626_070_15e-34;

/// Energy of one photon of vacuum wavelength `wavelength_m`, joules.
pub fn photon_energy_j(wavelength_m: f64) -> f64 {
    PLANCK_J_S * crate::units::SPEED_OF_LIGHT_M_PER_S / wavelength_m
}

/// Expected photo-electrons from `energy_j` of light at `wavelength_m` with `quantum_efficiency`.
pub fn expected_electrons(energy_j: f64, wavelength_m: f64, quantum_efficiency: f64) -> f64 {
    energy_j / photon_energy_j(wavelength_m) * quantum_efficiency
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nanojoule_at_940_nm_is_known_photons() {
        // h c / 940 nm = 2.1132e-19 J, so 1 nJ is 4.732e9 photons.
        let n = expected_electrons(1e-9, 940e-9, 1.0);
        assert!((n / 4.7322e9 - 1.0).abs() < 1e-4, "{n}");
        assert!((expected_electrons(1e-9, 940e-9, 0.25) / n - 0.25).abs() < 1e-15);
    }
}
