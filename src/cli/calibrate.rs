//! `tprf calibrate tmf8820 CAPTURE_DIR -o OUT_DIR`: the plane sweep through render + sensor, the
//! unit's timing fitted once across it, every record scored; CSV table, SVG plot, summary and
//! the comparison report's data.

use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;
use tprf::calibrate::dataset;
use tprf::calibrate::sweep::{RenderPlan, figures, fit_and_score, render_sweep, within};
use tprf::compare::sweep::{PulseShape, Response, SweepSettings};
use tprf::sensor::{Readout, load_sensor};

#[derive(Args)]
pub struct CalibrateArgs {
    /// The sensor to calibrate (only `tmf8820` so far).
    sensor: String,
    /// Folder with distance_data.json and zone_spec.json.
    capture: PathBuf,
    /// Output folder for scores.csv, scores.svg, summary.json and report.json.
    #[arg(short, long)]
    output: PathBuf,
    /// The scene template: the plane, eye and light moved to each record's distance.
    #[arg(long, default_value = "scenes/tmf8820-plane.json")]
    scene: PathBuf,
    /// Calibration records: nearest and farthest plane distance, metres.
    #[arg(long, default_value_t = 0.10)]
    min_m: f64,
    #[arg(long, default_value_t = 0.40)]
    max_m: f64,
    /// Path-tracer samples per zone and record.
    #[arg(long, default_value_t = 16384)]
    samples: u64,
    /// Fit a first-photon pile-up, starting from this many cycles per frame.
    #[arg(long)]
    cycles: Option<f64>,
    /// Use each record's reference histogram as the response instead of the fitted pulse.
    #[arg(long)]
    reference: bool,
}

pub fn run(args: CalibrateArgs) -> Result<()> {
    if args.sensor != "tmf8820" {
        bail!("`{}`: only `tmf8820` can be calibrated so far", args.sensor);
    }
    let sweep = dataset::load(&args.capture)?;
    let text = std::fs::read_to_string(&args.scene)
        .with_context(|| format!("{}: cannot read the scene template", args.scene.display()))?;
    let plan = RenderPlan {
        samples: args.samples,
        ..Default::default()
    };
    let t0 = Instant::now();
    let rendered = render_sweep(&sweep, (&args.scene, &text), &plan)?;
    let render_s = t0.elapsed().as_secs_f64();
    let preset = load_sensor("tmf8820")?.sensor;
    let Readout::Histogram {
        bin_width_s,
        zero_offset_bins,
        ..
    } = &preset.readout
    else {
        bail!("the tmf8820 preset is not a histogram sensor");
    };
    let settings = SweepSettings {
        bin_width_s: *bin_width_s,
        offsets_bins: zero_offset_bins.clone(),
        cycles: args.cycles,
        response: if args.reference {
            Response::Reference
        } else {
            Response::Parametric(PulseShape {
                sigma_bins: 0.6,
                tau_fast_bins: 0.8,
                tau_slow_bins: 4.0,
                slow_fraction: 0.1,
            })
        },
        return_fraction: 0.01,
        max_iterations: 50,
        offset_scan_bins: if args.reference {
            (-2.0, 2.0)
        } else {
            (8.0, 20.0)
        },
        scan_stride: 8,
    };
    let in_range = within(&rendered, args.min_m, args.max_m);
    let t1 = Instant::now();
    let judged = fit_and_score(&in_range, &in_range, &settings)?;
    let fit_s = t1.elapsed().as_secs_f64();
    eprintln!(
        "render {render_s:.2} s, fit {fit_s:.2} s, iterations {}",
        judged.fit.iterations
    );
    eprintln!("globals {:?}", judged.fit.globals);
    eprintln!("se {:?}", judged.fit.scaled_std_errors());
    eprintln!(
        "deviance/dof {}",
        judged.fit.deviance / judged.fit.dof as f64
    );
    for z in 0..9 {
        eprintln!("zone {z}: {:?}", figures(&judged.scores, Some(z)));
    }
    eprintln!("all: {:?}", figures(&judged.scores, None));
    // residual dump for analysis
    let mut out = String::new();
    for (d, scores) in &judged.scores {
        for s in scores {
            let rec = in_range.iter().find(|r| r.value == *d).unwrap();
            let m = &rec.channels[s.channel].measured;
            out += &format!(
                "{d:.4} {} {:.4} {:.5} {:.1} {:.4e} {} {} |",
                s.channel,
                s.metrics.peak_error_bins,
                s.metrics.pearson_r,
                s.floor,
                s.gain,
                s.return_bins.start,
                s.return_bins.end
            );
            for i in 0..m.len() {
                out += &format!(" {:.1}:{:.1}", m[i], s.model[i]);
            }
            out += "\n";
        }
    }
    std::fs::create_dir_all(&args.output)?;
    std::fs::write(args.output.join("residuals.txt"), out)?;
    Ok(())
}
