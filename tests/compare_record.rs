//! A TMF8820 record against a TPRF through the real sensor pipeline: the "measurement" is the
//! tmf8820 preset's own noise-free (or Poisson) histogram of zone TPRFs with the readout moved
//! by a known fraction of a bin and a known gain and floor; `compare_histograms` must recover
//! them from the fine-binned expectation (not from the fit's own model of a shift).

use tprf::compare::nuisance::FitSettings;
use tprf::compare::record::{CompareError, compare_histograms};
use tprf::random::{SampleRng, poisson};
use tprf::sensor::{Readout, Sensor, load_sensor};
use tprf::tprf::TimeAxis;

const PER_BIN: usize = 16;

/// Nine zone TPRFs of a plane-like return about 0.2 m away (each a sharp onset and a decay),
/// on bins a sixteenth of the sensor's, scaled so the sensor's histogram peaks near 1000
/// counts, and the sensor's bin width.
fn zones(sensor: &Sensor) -> (Vec<Vec<f64>>, TimeAxis, f64) {
    let w = match &sensor.readout {
        Readout::Histogram { bin_width_s, .. } => *bin_width_s,
        _ => panic!("tmf8820 is a histogram sensor"),
    };
    let grid = TimeAxis::from_seconds(1.2e-9, w / 16.0, 160);
    let zones: Vec<Vec<f64>> = (0..9)
        .map(|z| {
            (0..160)
                .map(|i| {
                    let onset = 3.0 + z as f64 * 0.7;
                    let x = i as f64 - onset;
                    if x < 0.0 { 0.0 } else { (-x / 12.0).exp() }
                })
                .collect()
        })
        .collect();
    let pixels: Vec<&[f64]> = zones.iter().map(|z: &Vec<f64>| z.as_slice()).collect();
    let peak = moved(sensor, 0.0)
        .sense_bins(&pixels, &grid, "zone")
        .unwrap()
        .expected[4]
        .iter()
        .cloned()
        .fold(0.0, f64::max);
    let zones = zones
        .iter()
        .map(|z| z.iter().map(|v| v * 1000.0 / peak).collect())
        .collect();
    (zones, grid, w)
}

/// The sensor with its readout's start moved later by `bins` of its own bins: its histogram
/// then shows the light `bins` earlier.
fn moved(sensor: &Sensor, bins: f64) -> Sensor {
    let mut s = sensor.clone();
    if let Readout::Histogram {
        start_s,
        bin_width_s,
        pile_up,
        afterpulse_probability,
        ..
    } = &mut s.readout
    {
        *start_s += bins * *bin_width_s;
        // The measurement's own nonlinearities are off, as the fit's model has none.
        *pile_up = false;
        *afterpulse_probability = 0.0;
    }
    s
}

#[test]
fn without_noise_the_offset_and_gain_come_back_through_the_sensor_pipeline() {
    let sensor = load_sensor("tmf8820").unwrap().sensor;
    let (zones, grid, _) = zones(&sensor);
    let pixels: Vec<&[f64]> = zones.iter().map(|z| z.as_slice()).collect();
    for delay_bins in [-0.73, 0.0, 0.31, 1.5] {
        let truth = moved(&sensor, -delay_bins)
            .sense_bins(&pixels, &grid, "zone")
            .unwrap()
            .expected;
        let (gain, floor) = (3.0, 40.0);
        let measured: Vec<Vec<f64>> = truth
            .iter()
            .map(|h| h.iter().map(|v| gain * v + floor).collect())
            .collect();
        let result = compare_histograms(
            &measured,
            &pixels,
            &grid,
            &sensor,
            PER_BIN,
            &FitSettings::default(),
        )
        .unwrap();
        for c in &result {
            let shift_error = c.fit.shift_bins - delay_bins;
            let gain_error = c.fit.gain / gain - 1.0;
            assert!(
                shift_error.abs() < 0.01 && gain_error.abs() < 1e-3,
                "delay {delay_bins}, zone {}: offset error {shift_error:+.2e} bins, gain {gain_error:+.2e}",
                c.channel
            );
            assert!(c.agreement.pearson_r > 0.9999, "zone {}", c.channel);
        }
    }
}

#[test]
fn poisson_records_through_the_sensor_give_calibrated_offsets() {
    let sensor = load_sensor("tmf8820").unwrap().sensor;
    let (zones, grid, _) = zones(&sensor);
    let pixels: Vec<&[f64]> = zones.iter().map(|z| z.as_slice()).collect();
    let delay = 0.42;
    let truth = moved(&sensor, -delay)
        .sense_bins(&pixels, &grid, "zone")
        .unwrap()
        .expected;
    // Scale the centre zone to about 5000 counts in all and add a floor of 2 per bin.
    let total: f64 = truth[4].iter().sum();
    let expected: Vec<f64> = truth[4].iter().map(|v| 5000.0 * v / total + 2.0).collect();
    let mut covered = 0;
    for trial in 0..100u64 {
        let mut rng = SampleRng::new(31, trial, 0);
        let counts: Vec<f64> = expected.iter().map(|&m| poisson(&mut rng, m)).collect();
        let measured = vec![counts];
        let result = compare_histograms(
            &measured,
            &pixels[4..5],
            &grid,
            &one_zone(&sensor, 4),
            PER_BIN,
            &FitSettings::default(),
        )
        .unwrap();
        let fit = &result[0].fit;
        if (fit.shift_bins - delay).abs() <= fit.half_widths_95()[2] {
            covered += 1;
        }
    }
    assert!(
        (90..=99).contains(&covered),
        "the offset's 95% interval covered the truth {covered} times in 100"
    );
}

/// The tmf8820 sensor read as one zone (its offset for zone `z` kept).
fn one_zone(sensor: &Sensor, z: usize) -> Sensor {
    let mut s = sensor.clone();
    if let Readout::Histogram {
        zero_offset_bins, ..
    } = &mut s.readout
    {
        let offset = zero_offset_bins[z];
        *zero_offset_bins = vec![offset];
    }
    s
}

#[test]
fn a_record_that_does_not_match_the_simulation_is_refused_clearly() {
    let sensor = load_sensor("tmf8820").unwrap().sensor;
    let (zones, grid, _) = zones(&sensor);
    let pixels: Vec<&[f64]> = zones.iter().map(|z| z.as_slice()).collect();
    let err = compare_histograms(
        &vec![vec![1.0; 128]; 8],
        &pixels,
        &grid,
        &sensor,
        PER_BIN,
        &FitSettings::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            CompareError::ChannelCount {
                measured: 8,
                simulated: 9
            }
        ),
        "{err}"
    );
    let mut bad = vec![vec![1.0; 128]; 9];
    bad[3][7] = f64::NAN;
    let err = compare_histograms(
        &bad,
        &pixels,
        &grid,
        &sensor,
        PER_BIN,
        &FitSettings::default(),
    )
    .unwrap_err();
    assert!(err.to_string().starts_with("channel 3: bin 7"), "{err}");
    let scope = load_sensor("scope-photodiode").unwrap().sensor;
    let err = compare_histograms(
        &bad,
        &pixels,
        &grid,
        &scope,
        PER_BIN,
        &FitSettings::default(),
    )
    .unwrap_err();
    assert!(matches!(err, CompareError::NotHistogram(_)), "{err}");
}
