//! The issue's real-data check: the TMF8820 forward model against the measured plane sweep, with
//! the bin width and zone offsets fitted once on 0.10-0.40 m and only gain and ambient per record.

use tprf::calibrate::dataset;
use tprf::calibrate::fit::{Model, Preparation, calibrate, median_p90, score};

#[test]
fn the_forward_model_meets_the_issue_targets_on_the_real_sweep() {
    let folder =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("captures/tmf8820-plane-distance");
    let sweep = dataset::load(&folder).expect("the shipped capture loads");
    let model = Model::new(&sweep);
    let cal = calibrate(&model, 0.10, 0.40, (85e-12, 100e-12));
    let scores: Vec<_> = sweep
        .records
        .iter()
        .filter(|r| r.distance_m >= 0.10 - 1e-9 && r.distance_m <= 0.40 + 1e-9)
        .flat_map(|r| {
            (0..9)
                .filter_map(|z| score(&model, r, z, &cal, Preparation::Raw))
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(scores.len(), 121 * 9);
    let centre: Vec<_> = scores.iter().filter(|s| s.zone == 4).collect();
    let (pe_med, pe_p90) = median_p90(
        &mut centre
            .iter()
            .map(|s| s.peak_error_bins.abs())
            .collect::<Vec<_>>(),
    );
    let (r_med, _) = median_p90(&mut centre.iter().map(|s| s.pearson_r).collect::<Vec<_>>());
    let (all_pe_med, _) = median_p90(
        &mut scores
            .iter()
            .map(|s| s.peak_error_bins.abs())
            .collect::<Vec<_>>(),
    );
    let (all_r_med, _) = median_p90(&mut scores.iter().map(|s| s.pearson_r).collect::<Vec<_>>());
    let (all_rs_med, _) = median_p90(
        &mut scores
            .iter()
            .map(|s| s.pearson_r_shifted)
            .collect::<Vec<_>>(),
    );
    let report = format!(
        "width {:.2} ps; centre |peak err| median {pe_med:.3} p90 {pe_p90:.3}, r median {r_med:.4}; \
         all zones |peak err| median {all_pe_med:.3}, r median {all_r_med:.4}, shifted {all_rs_med:.4}",
        cal.bin_width_s * 1e12
    );
    // The issue's targets, unchanged.
    assert!(pe_med <= 0.1, "{report}");
    assert!(pe_p90 <= 0.2, "{report}");
    assert!(r_med >= 0.99, "{report}");
    assert!(all_r_med >= 0.98, "{report}");
    assert!(all_pe_med <= 0.15, "{report}");
    // Removing the timing can only help the shape score.
    assert!(all_rs_med >= all_r_med, "{report}");
    // The fitted bin width is within the 91-93 ps the data's README and the published calibration
    // give, widened by 2 % for the geometry the fit absorbs.
    assert!((89e-12..97e-12).contains(&cal.bin_width_s), "{report}");
}
