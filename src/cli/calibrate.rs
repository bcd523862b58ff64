//! `tprf calibrate tmf8820 CAPTURE_DIR -o OUT_DIR`: fit the TMF8820's timing calibration to the
//! plane-distance sweep, score the forward model, write a CSV table, an SVG plot and a summary.

use anyhow::{Context, Result, bail};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use tprf::calibrate::dataset;
use tprf::calibrate::fit::{
    Model, Preparation, Score, calibrate, fit_cycles, median_p90, records_within, score,
};
use tprf::calibrate::held_out::{Split, held_out_scores};
use tprf::calibrate::report::{plot_svg, write_csv};

#[derive(Args)]
pub struct CalibrateArgs {
    /// The sensor to calibrate (only `tmf8820` so far).
    sensor: String,
    /// Folder with distance_data.json and zone_spec.json.
    capture: PathBuf,
    /// Output folder for scores.csv, scores.svg and summary.json.
    #[arg(short, long)]
    output: PathBuf,
    /// Calibration records: nearest and farthest plane distance, metres.
    #[arg(long, default_value_t = 0.10)]
    min_m: f64,
    #[arg(long, default_value_t = 0.40)]
    max_m: f64,
    /// Laser cycles assumed for the pile-up (Coates) check of the near records.
    #[arg(long, default_value_t = 4e6)]
    cycles: f64,
}

/// The summary figures of one set of scores.
pub fn summarise(scores: &[Score]) -> serde_json::Value {
    let pick = |zone_filter: &dyn Fn(usize) -> bool, f: &dyn Fn(&Score) -> f64| -> Vec<f64> {
        scores
            .iter()
            .filter(|s| zone_filter(s.zone))
            .map(f)
            .collect()
    };
    let centre = |z: usize| z == 4;
    let all = |_: usize| true;
    let (c_pe_med, c_pe_p90) = median_p90(&mut pick(&centre, &|s| s.peak_error_bins.abs()));
    let (c_r_med, _) = median_p90(&mut pick(&centre, &|s| s.pearson_r));
    let (c_rs_med, _) = median_p90(&mut pick(&centre, &|s| s.pearson_r_shifted));
    let (a_pe_med, a_pe_p90) = median_p90(&mut pick(&all, &|s| s.peak_error_bins.abs()));
    let (a_r_med, _) = median_p90(&mut pick(&all, &|s| s.pearson_r));
    let (a_rs_med, _) = median_p90(&mut pick(&all, &|s| s.pearson_r_shifted));
    serde_json::json!({
        "records": scores.iter().filter(|s| s.zone == 4).count(),
        "centre_zone": { "abs_peak_error_bins_median": c_pe_med, "abs_peak_error_bins_p90": c_pe_p90,
                         "pearson_r_median": c_r_med, "pearson_r_shifted_median": c_rs_med },
        "all_zones": { "abs_peak_error_bins_median": a_pe_med, "abs_peak_error_bins_p90": a_pe_p90,
                       "pearson_r_median": a_r_med, "pearson_r_shifted_median": a_rs_med },
    })
}

pub fn run(args: CalibrateArgs) -> Result<()> {
    if args.sensor != "tmf8820" {
        bail!("`{}`: only `tmf8820` can be calibrated so far", args.sensor);
    }
    if args.min_m.is_nan() || args.min_m >= args.max_m || args.cycles.is_nan() || args.cycles <= 0.0
    {
        bail!("need --min-m below --max-m and positive --cycles");
    }
    let sweep = dataset::load(&args.capture)?;
    eprintln!(
        "fitting bin width and 9 zone offsets on {} records ({} to {} m)",
        sweep
            .records
            .iter()
            .filter(|r| r.distance_m >= args.min_m - 1e-9 && r.distance_m <= args.max_m + 1e-9)
            .count(),
        args.min_m,
        args.max_m
    );
    let model = Model::new(&sweep);
    let cal = calibrate(&model, args.min_m, args.max_m, (85e-12, 100e-12));
    let score_all = |prep: Preparation, near: bool| -> Vec<Score> {
        sweep
            .records
            .iter()
            .filter(|r| {
                let inside = r.distance_m >= args.min_m - 1e-9 && r.distance_m <= args.max_m + 1e-9;
                if near {
                    r.distance_m < args.min_m - 1e-9
                } else {
                    inside
                }
            })
            .flat_map(|r| {
                (0..dataset::ZONES)
                    .filter_map(|z| score(&model, r, z, &cal, prep))
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let scores = score_all(Preparation::Raw, false);
    let near_raw = score_all(Preparation::Raw, true);
    let near_coates = score_all(
        Preparation::Coates {
            cycles: args.cycles,
        },
        true,
    );
    // How far one global cycle count, fitted on the near records, takes the pile-up model.
    let (best_cycles, _) = fit_cycles(&model, &cal, args.min_m, (1e6, 3e7), 41);
    let near_fitted = score_all(
        Preparation::Coates {
            cycles: best_cycles,
        },
        true,
    );

    // The figures above are in-sample (the timing is fitted on the records it is scored on); these
    // score only records the fit did not see.
    let in_range = records_within(&sweep, args.min_m, args.max_m);
    let mid_m = 0.5 * (args.min_m + args.max_m);
    let held_out = |split: Split, description: String| {
        let (cal, scores, fitted) = held_out_scores(&model, &in_range, split, (85e-12, 100e-12));
        serde_json::json!({
            "split": description,
            "fitted_records": fitted,
            "bin_width_s": cal.bin_width_s,
            "scores": summarise(&scores),
        })
    };
    let held_out_alternate = held_out(
        Split::Alternate,
        "records sorted by distance: ranks 0, 2, 4, ... fit, ranks 1, 3, 5, ... scored".into(),
    );
    let held_out_far = held_out(
        Split::NearFitsFar { fit_max_m: mid_m },
        format!(
            "records at {} to {mid_m} m fit, those beyond {mid_m} m scored",
            args.min_m
        ),
    );

    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create the output folder", args.output.display()))?;
    let mut everything: Vec<Score> = near_raw.clone();
    everything.extend(scores.iter().cloned());
    let csv_path = args.output.join("scores.csv");
    let mut file = std::io::BufWriter::new(
        std::fs::File::create(&csv_path)
            .with_context(|| format!("{}: cannot create", csv_path.display()))?,
    );
    write_csv(&everything, &mut file)
        .with_context(|| format!("{}: writing", csv_path.display()))?;
    file.flush()?;
    let svg = plot_svg(
        &everything,
        "TMF8820 plane sweep: forward model against measurement (raw histograms)",
    )?;
    let svg_path = args.output.join("scores.svg");
    std::fs::write(&svg_path, svg).with_context(|| format!("{}: writing", svg_path.display()))?;
    let summary = serde_json::json!({
        "calibration": { "bin_width_s": cal.bin_width_s, "zero_offset_bins": cal.zero_offset_bins,
                         "fitted_on_m": [args.min_m, args.max_m] },
        "calibration_range": summarise(&scores),
        "held_out_alternate": held_out_alternate,
        "held_out_far": held_out_far,
        "below_range_raw": summarise(&near_raw),
        "below_range_coates": { "assumed_cycles": args.cycles, "scores": summarise(&near_coates) },
        "below_range_coates_fitted_cycles": { "cycles": best_cycles,
            "note": "one extra global parameter fitted on the near records only (not part of the main check)",
            "scores": summarise(&near_fitted) },
        "scores_csv": "scores.csv (distance_m, zone, peaks in bins from the histogram start, errors in bins, r)",
    });
    let summary_path = args.output.join("summary.json");
    std::fs::write(
        &summary_path,
        serde_json::to_string_pretty(&summary)? + "\n",
    )
    .with_context(|| format!("{}: writing", summary_path.display()))?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}
