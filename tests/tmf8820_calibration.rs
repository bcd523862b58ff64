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

/// The closed-form zone model against the renderer: `scenes/tmf8820-plane.json` (the same zones,
/// a plane 0.2 m away, albedo 0.5, a 1 J isotropic point light) rendered by the deterministic
/// cells method must carry, per zone (to 1e-5; both are 64 x 64 midpoint quadratures, in tan and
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
            ((total_render - total_closed) / total_closed).abs() < 1e-5,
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
            peak_gap.abs() < 0.005 && r > 0.99999,
            "zone {zone}: peak gap {peak_gap} bins, r {r}"
        );
    }
}
