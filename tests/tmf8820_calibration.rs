//! The real-data check: the TMF8820 plane sweep through the renderer and the sensor
//! model, the unit's timing and response fitted once on 0.10-0.40 m and only gain and floor per
//! record and zone; and the closed-form plane as the oracle of the rendered zones.

use std::path::Path;
use tprf::calibrate::dataset;
use tprf::calibrate::plane::ZoneDirections;
use tprf::calibrate::sweep::{
    CalibrationSettings, RenderPlan, calibrate_sweep, figures, record_overrides, tmf8820_start,
};
use tprf::render::{Method, RenderSettings, render};
use tprf::scene::template::parse_with_overrides;
use tprf::sensor::{Readout, load_sensor};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The rendered zones against the closed form (`calibrate::plane`: cos^4 / d^2 over each zone's
/// angular rectangle by a 256 x 256 midpoint rule, paths 2 d / cos), bin by bin on the render's own grid, in units of the
/// render's standard error, at the nearest and farthest scored distances and the sample count
/// the calibration renders with.
#[test]
fn the_rendered_zones_match_the_closed_form_plane_within_their_own_error() {
    let sweep = dataset::load(&root().join("captures/tmf8820-plane-distance")).unwrap();
    let path = root().join("scenes/tmf8820-plane.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let plan = RenderPlan::default();
    // rho I / pi for albedo 0.5 and a 1 J isotropic point light.
    let scale = 0.5 / (4.0 * std::f64::consts::PI) / std::f64::consts::PI;
    let (mut worst, mut chi2, mut n) = (0.0f64, 0.0, 0usize);
    for d in [0.1, 0.4] {
        let scene =
            parse_with_overrides(&path, &text, &record_overrides(d, &sweep.zones, &plan)).unwrap();
        let settings = RenderSettings {
            samples: plan.samples,
            seed: 7,
            max_bounces: 1,
            ..Default::default()
        };
        let (tprf, _) = render(&scene, Method::Path, &settings, &|_| {}).unwrap();
        let axis = tprf.axis;
        for (zone, fov) in sweep.zones.iter().enumerate() {
            let mut closed = vec![0.0; axis.count];
            for &(sec, w) in &ZoneDirections::with_side(fov, 256).directions {
                let bin = axis
                    .bin_of_path_m(2.0 * d * sec)
                    .expect("inside the window");
                closed[bin] += w * scale / (d * d);
            }
            let rendered = tprf.pixel_total(zone);
            let (total_r, total_c): (f64, f64) = (rendered.iter().sum(), closed.iter().sum());
            let z_total = (total_r - total_c) / tprf.pixel_sum_variance[zone].sqrt();
            assert!(z_total.abs() < 4.0, "{d} m zone {zone}: total z {z_total}");
            for (k, (&r, &c)) in rendered.iter().zip(&closed).enumerate() {
                let se = tprf.total_std_error(zone * axis.count + k);
                if c == 0.0 && r == 0.0 {
                    continue;
                }
                // A bin the render never reached has no variance estimate: the closed form must
                // hold next to nothing there.
                if se == 0.0 {
                    assert!(
                        c < 1e-3 * total_c,
                        "{d} m zone {zone} bin {k}: {c} unrendered"
                    );
                    continue;
                }
                let z = (r - c) / se;
                worst = worst.max(z.abs());
                chi2 += z * z;
                n += 1;
            }
        }
    }
    eprintln!(
        "largest |z| {worst:.2}, chi-square per bin {:.3} over {n} bins",
        chi2 / n as f64
    );
    assert!(worst < 4.5, "largest |z| {worst}");
    assert!(
        chi2 / (n as f64) < 1.5,
        "chi-square per bin {}",
        chi2 / n as f64
    );
}

/// Every figure the README quotes, from the same computation as `tprf calibrate tmf8820`
/// (deterministic: seeds per record, fixed thread-independent reductions), each to one unit of
/// its last quoted digit.
#[test]
fn the_rendered_sweep_against_the_real_tmf8820() {
    let sweep = dataset::load(&root().join("captures/tmf8820-plane-distance")).unwrap();
    let path = root().join("scenes/tmf8820-plane.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let preset = load_sensor("tmf8820").unwrap().sensor;
    let Readout::Histogram {
        bin_width_s,
        zero_offset_bins,
        ..
    } = &preset.readout
    else {
        panic!("the preset reads histograms")
    };
    let settings = CalibrationSettings {
        min_m: 0.10,
        max_m: 0.40,
        plan: RenderPlan::default(),
        start: tmf8820_start(*bin_width_s, zero_offset_bins, Some(4e6), true, false),
    };
    let outcome = calibrate_sweep(&sweep, (&path, &text), &settings).unwrap();
    let fit = &outcome.in_sample.fit;
    let line = |name: &str, f: tprf::calibrate::sweep::Figures| {
        format!(
            "{name}: median {:.3}, p90 {:.3} bins, r {:.4} ({} scores)",
            f.abs_peak_error_median, f.abs_peak_error_p90, f.pearson_r_median, f.count
        )
    };
    let c = figures(&outcome.in_sample.scores, Some(4));
    let a = figures(&outcome.in_sample.scores, None);
    let report = format!(
        "width {:.2} ps, cycles {:.3e}, deviance/dof {:.1}; {}; {}; render noise rms {:.2} max {:.2}",
        fit.globals.bin_width_s * 1e12,
        fit.globals.cycles.unwrap(),
        fit.deviance / fit.dof as f64,
        line("centre", c),
        line("all", a),
        outcome.render_noise.rms,
        outcome.render_noise.max
    );
    eprintln!("{report}");
    assert_eq!((c.count, a.count), (121, 121 * 9));
    // Measured (README "Against a real TMF8820"): width 93.50 ps; centre 0.033 / 0.081 bins, r
    // 0.9973; all zones 0.031 / 0.092 bins, r 0.9974.
    assert!(
        (93.49e-12..93.51e-12).contains(&fit.globals.bin_width_s),
        "{report}"
    );
    assert!(
        c.abs_peak_error_median <= 0.034 && c.abs_peak_error_p90 <= 0.082,
        "{report}"
    );
    assert!(
        a.abs_peak_error_median <= 0.032 && a.abs_peak_error_p90 <= 0.093,
        "{report}"
    );
    assert!(
        c.pearson_r_median >= 0.9972 && a.pearson_r_median >= 0.9973,
        "{report}"
    );
    // The peak targets are met; r misses 0.998 (see the README).
    assert!(c.abs_peak_error_median <= 0.05 && c.abs_peak_error_p90 <= 0.10);
    assert!(a.abs_peak_error_median <= 0.07);

    let alt_c = figures(&outcome.alternate.scores, Some(4));
    let alt_a = figures(&outcome.alternate.scores, None);
    let far_c = figures(&outcome.far.scores, Some(4));
    let far_a = figures(&outcome.far.scores, None);
    let near_c = figures(&outcome.near, Some(4));
    let near_a = figures(&outcome.near, None);
    let held = format!(
        "{}; {}; far {} ps: {}; {}; near: {}; {}",
        line("alternate centre", alt_c),
        line("alternate all", alt_a),
        outcome.far.fit.globals.bin_width_s * 1e12,
        line("far centre", far_c),
        line("far all", far_a),
        line("near centre", near_c),
        line("near all", near_a)
    );
    eprintln!("{held}");
    // Measured: alternate centre 0.035 / 0.062, r 0.9974, all 0.032 / 0.092, r 0.9975; far (fit
    // 0.10-0.25 m, width 92.28 ps) centre 0.164 / 0.328, r 0.9840, all 0.154 / 0.297, r 0.9893;
    // below 0.10 m centre 0.227 / 0.646, r 0.9707, all 0.182 / 0.353, r 0.9805.
    assert_eq!(
        (alt_c.count, far_c.count, near_c.count),
        (60, 60, 38),
        "{held}"
    );
    assert!(
        alt_c.abs_peak_error_median <= 0.035 && alt_c.abs_peak_error_p90 <= 0.063,
        "{held}"
    );
    assert!(
        alt_a.abs_peak_error_median <= 0.032 && alt_a.abs_peak_error_p90 <= 0.093,
        "{held}"
    );
    assert!(
        alt_c.pearson_r_median >= 0.9973 && alt_a.pearson_r_median >= 0.9974,
        "{held}"
    );
    assert!(
        (92.27e-12..92.29e-12).contains(&outcome.far.fit.globals.bin_width_s),
        "{held}"
    );
    assert!(
        far_c.abs_peak_error_median <= 0.165 && far_a.abs_peak_error_median <= 0.155,
        "{held}"
    );
    assert!(
        near_c.abs_peak_error_median <= 0.228 && near_c.pearson_r_median >= 0.9706,
        "{held}"
    );
    // The render's noise is well below the counts' (and far below the model's misfit).
    assert!(outcome.render_noise.rms < 0.35, "{report}");
}
