//! The sensor model end to end on closed-form TPRFs: CW depth of a plane within its stated
//! precision, Poisson statistics through the histogram readout, extreme photon levels.

use tprf::sensor::cw::CwDemodulation;
use tprf::sensor::sensitivity::Waveform;
use tprf::sensor::{LightEnvelope, NoiseSettings, Readout, Sensor};
use tprf::tprf::TimeAxis;

/// docs/ground-truths.md, the co-located plane: flat detector, co-located point light at height h over a Lambertian
/// plane, seen through a cone of half-angle a: per bin (64/5) rho I h^3 (la^-5 - lb^-5), paths
/// clipped to [2h, 2h / cos a]. Returns bins on a path grid converted to seconds.
fn plane_tprf(h: f64, half_angle_rad: f64, bins: usize) -> (Vec<f64>, TimeAxis) {
    let (rho, intensity) = (0.5, 1.0 / (4.0 * std::f64::consts::PI));
    let l0 = 2.0 * h;
    let l1 = 2.0 * h / half_angle_rad.cos();
    let width_m = (l1 - l0) / bins as f64;
    let values = (0..bins)
        .map(|i| {
            let la = l0 + width_m * i as f64;
            let lb = la + width_m;
            64.0 / 5.0 * rho * intensity * h.powi(3) * (la.powi(-5) - lb.powi(-5))
        })
        .collect();
    let c = tprf::units::SPEED_OF_LIGHT_M_PER_S;
    (values, TimeAxis::from_seconds(l0 / c, width_m / c, bins))
}

fn cw_sensor(seed: u64, shot: bool) -> Sensor {
    Sensor {
        description: "test CW".into(),
        light: LightEnvelope::Impulse { delay_s: 0.0 },
        jitter: None,
        pulse_energy_j: 2.5e-8,
        wavelength_m: 850e-9,
        quantum_efficiency: 0.3,
        aperture_m2: 1e-5,
        cycles: 2e4,
        ambient_electrons_per_s: 1e6,
        dark_counts_per_s: 0.0,
        readout: Readout::Cw(CwDemodulation {
            frequency_hz: 2e7,
            phase_steps: 4,
            waveform: Waveform::Sine,
        }),
        noise: NoiseSettings {
            shot,
            awgn: 0.0,
            shots: 1,
            seed,
        },
    }
}

/// The CW camera recovers a plane's depth: noise-free within the cone's own path spread, and
/// with shot noise with the scatter its stated precision predicts (200 seeds; the sample standard
/// deviation of 200 normal draws is within 20 % of the truth at 4 sigma, and the mean error within
/// 5 standard errors).
#[test]
fn cw_tof_recovers_the_depth_of_a_plane_within_its_precision() {
    let h = 1.5;
    let a = 2f64.to_radians();
    let (bins, grid) = plane_tprf(h, a, 64);
    let exact = cw_sensor(0, false)
        .sense_bins(&[&bins], &grid, "pixel")
        .unwrap();
    let est = exact.cw.as_ref().unwrap()[0];
    let spread = h * (1.0 / a.cos() - 1.0);
    assert!(
        est.depth_m >= h - 1e-9 && est.depth_m <= h + spread,
        "{}",
        est.depth_m
    );

    let Readout::Cw(cw) = cw_sensor(0, false).readout else {
        unreachable!()
    };
    let precision = cw.depth_precision_m(est.offset, est.amplitude);
    assert!(precision > 0.0 && precision < 0.01, "{precision}");
    let n = 200;
    let errors: Vec<f64> = (0..n)
        .map(|seed| {
            let m = cw_sensor(seed, true)
                .sense_bins(&[&bins], &grid, "pixel")
                .unwrap();
            m.cw.unwrap()[0].depth_m - est.depth_m
        })
        .collect();
    let mean = errors.iter().sum::<f64>() / n as f64;
    let sd = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    assert!(
        (sd / precision - 1.0).abs() < 0.2,
        "scatter {sd} vs stated {precision}"
    );
    assert!(
        mean.abs() < 5.0 * precision / (n as f64).sqrt(),
        "bias {mean}"
    );
}

fn histogram_sensor(level_scale: f64, seed: u64, pile_up: bool, cycles: f64) -> Sensor {
    Sensor {
        description: "test histogram".into(),
        light: LightEnvelope::Gaussian {
            center_s: 1e-9,
            fwhm_s: 0.2e-9,
        },
        jitter: Some(LightEnvelope::Gaussian {
            center_s: 0.0,
            fwhm_s: 0.1e-9,
        }),
        // electrons_per_value = E A QE / (h c / lambda): choose E to give `level_scale`.
        pulse_energy_j: level_scale * tprf::sensor::photons::photon_energy_j(940e-9),
        wavelength_m: 940e-9,
        quantum_efficiency: 1.0,
        aperture_m2: 1.0,
        cycles,
        ambient_electrons_per_s: 0.0,
        dark_counts_per_s: 0.0,
        readout: Readout::Histogram {
            start_s: 0.0,
            bin_width_s: 0.1e-9,
            bins: 64,
            zero_offset_bins: vec![],
            pile_up,
            afterpulse_probability: 0.0,
            afterpulse_tau_s: 0.0,
        },
        noise: NoiseSettings {
            shot: true,
            awgn: 0.0,
            shots: 1,
            seed,
        },
    }
}

/// Noise-free, the histogram holds every photo-electron (energy conserved through the pulse and
/// the jitter); with shot noise each bin's mean and variance over many seeds match the expected
/// count (z scores from the Poisson variance: Var(mean) = m / n, Var(s^2) ~ (m + 2 m^2) / n).
#[test]
fn histogram_counts_are_poisson_about_the_conserved_mean() {
    let input = vec![1.0, 2.0, 1.0];
    let grid = TimeAxis::from_seconds(2e-9, 0.05e-9, 3);
    let sensor = histogram_sensor(10.0, 0, false, 1.0);
    let m = sensor.sense_bins(&[&input], &grid, "pixel").unwrap();
    let total: f64 = m.expected[0].iter().sum();
    assert!((total - 40.0).abs() < 1e-9, "{total}");
    let peak = m.expected[0]
        .iter()
        .enumerate()
        .fold((0, 0.0), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
    let n = 4000;
    let (mut s, mut s2) = (0.0, 0.0);
    for seed in 0..n {
        let v = histogram_sensor(10.0, seed, false, 1.0)
            .sense_bins(&[&input], &grid, "pixel")
            .unwrap()
            .values[0][peak.0];
        s += v;
        s2 += v * v;
    }
    let mu = peak.1;
    let mean = s / n as f64;
    let var = s2 / n as f64 - mean * mean;
    let z_mean = (mean - mu) / (mu / n as f64).sqrt();
    let z_var = (var - mu) / ((mu + 2.0 * mu * mu) / n as f64).sqrt();
    assert!(
        z_mean.abs() < 5.0 && z_var.abs() < 5.0,
        "mean {mean} var {var} for {mu}"
    );
}

/// 1e-3 and 1e6 expected photons per bin: finite results, the mean conserved, pile-up bounded by
/// the cycle count, and the noisy values non-negative integers.
#[test]
fn extreme_photon_levels_stay_finite_and_correct() {
    let input = vec![1.0; 10];
    let grid = TimeAxis::from_seconds(2e-9, 0.1e-9, 10);
    for level in [1e-3, 1e6] {
        let m = histogram_sensor(level, 3, false, 1.0)
            .sense_bins(&[&input], &grid, "pixel")
            .unwrap();
        let total: f64 = m.expected[0].iter().sum();
        assert!(
            ((total - 10.0 * level) / (10.0 * level)).abs() < 1e-9,
            "{level}: {total}"
        );
        assert!(
            m.values[0]
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0 && v.fract() == 0.0)
        );
        let piled = histogram_sensor(level, 3, true, 1e3)
            .sense_bins(&[&input], &grid, "pixel")
            .unwrap();
        let piled_total: f64 = piled.expected[0].iter().sum();
        assert!(
            piled_total.is_finite() && piled_total <= 1e3 * (1.0 + 1e-12),
            "{piled_total}"
        );
    }
}

/// The scope chain keeps charge: the low-pass has unit DC gain, so the area under the expected
/// voltage (sum of samples x interval) equals electrons x e x transimpedance. The samples are
/// point values of a waveform smoother than their spacing, so the sum is a quadrature; 0.5 %
/// covers its error for a ~3 ns wide response sampled every 1 ns.
#[test]
fn the_scope_preset_conserves_charge() {
    let loaded = tprf::sensor::load_sensor("scope-photodiode").unwrap();
    let sensor = loaded.sensor;
    let grid = TimeAxis::from_seconds(5e-9, 1e-11, 1);
    let value = 1e-2; // J m^-2 per J emitted
    let m = sensor.sense_bins(&[&[value]], &grid, "pixel").unwrap();
    let electrons = value * sensor.electrons_per_value() * sensor.cycles;
    let Readout::Scope {
        sample_interval_s,
        transimpedance_ohm,
        ..
    } = sensor.readout
    else {
        panic!("scope-photodiode is a scope readout");
    };
    let area: f64 = m.expected[0].iter().sum::<f64>() * sample_interval_s;
    let expect = electrons * tprf::sensor::pipeline::ELEMENTARY_CHARGE_C * transimpedance_ohm;
    assert!(
        ((area - expect) / expect).abs() < 5e-3,
        "{area} V s vs {expect} V s"
    );
    // The noisy values are ADC levels: whole codes of the 8-bit range.
    let lsb = 0.16 / 256.0;
    assert!(
        m.values[0]
            .iter()
            .all(|v| (((v + 0.02) / lsb) - ((v + 0.02) / lsb).round()).abs() < 1e-6)
    );
}
