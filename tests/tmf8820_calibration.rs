//! The issue's real-data check: the TMF8820 forward model against the measured plane sweep, with
//! the bin width and zone offsets fitted once on 0.10-0.40 m and only gain and ambient per record.

use tprf::calibrate::dataset;
use tprf::calibrate::fit::{
    Model, Preparation, Score, calibrate, median_p90, records_within, score,
};
use tprf::calibrate::held_out::{Split, held_out_scores};

/// Medians and p90 of one set of scores: (centre |peak error| median, p90, centre r median,
/// all-zone |peak error| median, p90, all-zone r median).
fn figures(scores: &[Score]) -> [f64; 6] {
    let abs_pe = |zone: Option<usize>| -> Vec<f64> {
        scores
            .iter()
            .filter(|s| zone.is_none_or(|z| s.zone == z))
            .map(|s| s.peak_error_bins.abs())
            .collect()
    };
    let r = |zone: Option<usize>| -> Vec<f64> {
        scores
            .iter()
            .filter(|s| zone.is_none_or(|z| s.zone == z))
            .map(|s| s.pearson_r)
            .collect()
    };
    let (c_pe, c_p90) = median_p90(&mut abs_pe(Some(4)));
    let (c_r, _) = median_p90(&mut r(Some(4)));
    let (a_pe, a_p90) = median_p90(&mut abs_pe(None));
    let (a_r, _) = median_p90(&mut r(None));
    [c_pe, c_p90, c_r, a_pe, a_p90, a_r]
}

/// The in-sample figures fit the timing on the records they score. Held out: fit on every other
/// record (by distance) and score the rest, and fit on 0.10-0.25 m and score 0.25-0.40 m.
#[test]
fn held_out_records_agree_as_well_as_the_fitted_ones() {
    let folder =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("captures/tmf8820-plane-distance");
    let sweep = dataset::load(&folder).expect("the shipped capture loads");
    let model = Model::new(&sweep);
    let in_range = records_within(&sweep, 0.10, 0.40);
    let (cal, alternate, fitted) =
        held_out_scores(&model, &in_range, Split::Alternate, (85e-12, 100e-12));
    assert_eq!((fitted, alternate.len()), (61, 60 * 9));
    let [c_pe, c_p90, c_r, a_pe, a_p90, a_r] = figures(&alternate);
    let report = format!(
        "alternate: width {:.2} ps; centre {c_pe:.3} / p90 {c_p90:.3} bins, r {c_r:.4}; all {a_pe:.3} bins, r {a_r:.4}",
        cal.bin_width_s * 1e12
    );
    eprintln!("{report}");
    // Measured, as the README quotes them (bounds one unit of the last quoted digit away):
    // width 94.91 ps, centre 0.063 / 0.134 bins, r 0.9917; all zones 0.058 / 0.146 bins, r 0.9927.
    assert!(
        (94.90e-12..94.92e-12).contains(&cal.bin_width_s),
        "{report}"
    );
    assert!(c_pe <= 0.064 && c_p90 <= 0.135 && c_r >= 0.9916, "{report}");
    assert!(a_pe <= 0.059 && a_p90 <= 0.147 && a_r >= 0.9926, "{report}");

    let (cal, far, fitted) = held_out_scores(
        &model,
        &in_range,
        Split::NearFitsFar { fit_max_m: 0.25 },
        (85e-12, 100e-12),
    );
    assert_eq!((fitted, far.len()), (61, 60 * 9));
    let [c_pe, c_p90, c_r, a_pe, a_p90, a_r] = figures(&far);
    let report = format!(
        "far: width {:.2} ps; centre {c_pe:.3} / p90 {c_p90:.3} bins, r {c_r:.4}; all {a_pe:.3} / p90 {a_p90:.3} bins, r {a_r:.4}",
        cal.bin_width_s * 1e12
    );
    eprintln!("{report}");
    // Measured, as the README quotes them: width 93.93 ps (94.93 from the whole range), centre
    // 0.034 / 0.063 bins, r 0.9939; all zones 0.117 / 0.363 bins, r 0.9909.
    assert!(
        (93.92e-12..93.94e-12).contains(&cal.bin_width_s),
        "{report}"
    );
    assert!(c_pe <= 0.035 && c_p90 <= 0.064 && c_r >= 0.9938, "{report}");
    assert!(a_pe <= 0.118 && a_p90 <= 0.364 && a_r >= 0.9908, "{report}");
}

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
    let [_, _, _, _, all_pe_p90, _] = figures(&scores);
    let centre_scores: Vec<Score> = centre.iter().map(|s| (*s).clone()).collect();
    let (c_rs_med, _) = median_p90(
        &mut centre_scores
            .iter()
            .map(|s| s.pearson_r_shifted)
            .collect::<Vec<_>>(),
    );
    let report = format!(
        "width {:.2} ps; centre |peak err| median {pe_med:.3} p90 {pe_p90:.3}, r median {r_med:.4}, \
         shifted {c_rs_med:.4}; all zones |peak err| median {all_pe_med:.3} p90 {all_pe_p90:.3}, \
         r median {all_r_med:.4}, shifted {all_rs_med:.4}",
        cal.bin_width_s * 1e12
    );
    // Each figure the README's table quotes, to within one unit of its last quoted digit (the
    // computation is deterministic). Measured: width 94.93 ps; centre 0.064 / 0.139 bins, r
    // 0.9917, shifted 0.9936; all zones 0.060 / 0.150 bins, r 0.9927, shifted 0.9952. The
    // issue's original targets (0.1 / 0.2 bins, r 0.99 and 0.98, 0.15 bins) are looser.
    assert!(pe_med <= 0.065 && pe_p90 <= 0.140, "{report}");
    assert!(r_med >= 0.9916 && c_rs_med >= 0.9935, "{report}");
    assert!(all_pe_med <= 0.061 && all_pe_p90 <= 0.151, "{report}");
    assert!(all_r_med >= 0.9926 && all_rs_med >= 0.9951, "{report}");
    // Removing the timing can only help the shape score.
    assert!(all_rs_med >= all_r_med, "{report}");
    // 94.93 ps: 2-4% above the 91-93 ps the data's README and the published calibration give.
    assert!(
        (94.92e-12..94.94e-12).contains(&cal.bin_width_s),
        "{report}"
    );
}

/// The closed-form zone model against the renderer: `scenes/tmf8820-plane.json` (the same zones,
/// a plane 0.2 m away, albedo 0.5, a 1 J isotropic point light) rendered by the deterministic
/// cells method must carry, per zone (to 5e-6, measured 3.5e-6 at worst; both are 64 x 64 midpoint quadratures, in tan and
/// angle coordinates), rho I / pi times the closed form's cos^4 / d^2 integral,
/// and give the same histogram through the tmf8820 preset.
#[test]
fn the_closed_form_zone_model_agrees_with_the_renderer() {
    use tprf::calibrate::plane::ZoneDirections;
    use tprf::render::{Method, RenderSettings, render};
    use tprf::sensor::load_sensor;
    use tprf::tprf::TimeAxis;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = tprf::scene::load(&root.join("scenes/tmf8820-plane.json")).unwrap();
    let settings = RenderSettings {
        max_bounces: 1,
        ..Default::default()
    };
    let (rendered, _) = render(&scene, Method::Cells, &settings, &|_| {}).unwrap();
    let sweep = dataset::load(&root.join("captures/tmf8820-plane-distance")).unwrap();
    let sensor = load_sensor("tmf8820").unwrap().sensor;
    let (rho, intensity, d) = (0.5, 1.0 / (4.0 * std::f64::consts::PI), 0.2);
    let fine = rendered.axis.width_s();
    let closed: Vec<(Vec<f64>, TimeAxis)> = sweep
        .zones
        .iter()
        .map(|z| {
            let (bins, grid) = ZoneDirections::new(z).tprf(d, fine);
            (
                bins.iter()
                    .map(|v| v * rho * intensity / std::f64::consts::PI)
                    .collect(),
                grid,
            )
        })
        .collect();
    let grid = rendered.axis.in_seconds();
    let from_render = sensor
        .sense_bins(
            &(0..9).map(|p| rendered.pixel_total(p)).collect::<Vec<_>>(),
            &grid,
            "zone",
        )
        .unwrap();
    for (zone, (bins, cgrid)) in closed.iter().enumerate() {
        let total_closed: f64 = bins.iter().sum();
        let total_render: f64 = rendered.pixel_total(zone).iter().sum();
        assert!(
            ((total_render - total_closed) / total_closed).abs() < 5e-6,
            "zone {zone}: renderer {total_render} vs closed form {total_closed}"
        );
        // Sense the closed form as a one-zone sensor carrying this zone's offset.
        let mut one = sensor.clone();
        if let tprf::sensor::Readout::Histogram {
            zero_offset_bins, ..
        } = &mut one.readout
        {
            let z = zero_offset_bins[zone];
            *zero_offset_bins = vec![z];
        }
        let from_closed = one
            .sense_bins(&[bins.as_slice()], cgrid, "zone")
            .unwrap()
            .expected[0]
            .clone();
        let rendered_hist = &from_render.expected[zone];
        let peak_gap = tprf::calibrate::fit::sub_bin_peak(rendered_hist)
            - tprf::calibrate::fit::sub_bin_peak(&from_closed);
        let r = tprf::calibrate::fit::pearson(rendered_hist, &from_closed);
        eprintln!(
            "zone {zone}: total {:+.2e} relative, peak gap {peak_gap:+.4} bins, r {r:.6}",
            (total_render - total_closed) / total_closed
        );
        assert!(
            peak_gap.abs() < 5e-4 && r > 0.99999,
            "zone {zone}: peak gap {peak_gap} bins, r {r}"
        );
    }
}
