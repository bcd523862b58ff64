//! The TMF8820 plane sweep through the renderer and the sensor model: each record's scene is the
//! plane template with the eye and the light moved to the record's distance (JSON-pointer
//! overrides), rendered by the path tracer over only the window its one-bounce paths can reach,
//! each record's own optical reference as its light envelope; the unit's timing fitted once
//! across the sweep by [`crate::compare::sweep`], per record only gain and floor.

use super::dataset::{Record, Sweep, ZoneFov};
use crate::compare::sweep::expected_counts;
use crate::compare::sweep::{
    ChannelScore, Globals, Response, SweepChannel, SweepError, SweepRecord, SweepSettings,
    score_records,
};
use crate::compare::unit_fit::START_PULSE;
pub use crate::compare::unit_fit::{Figures, Judged, figures, fit_and_score, median_p90};
use crate::render::{Method, RenderSettings, render};
use crate::scene::template::{Override, parse_with_overrides};
use crate::sensor::light::{LightEnvelope, reference_envelope};
use std::path::Path;

/// Bins at the start of the reference histogram that the pulse has not reached (its floor).
pub const REFERENCE_FLOOR_BINS: usize = 10;

/// How each record is rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderPlan {
    /// Path-tracer samples per zone.
    pub samples: u64,
    /// Width of the rendered TPRF's bins, metres of optical path.
    pub path_bin_m: f64,
    /// Path margin either side of the window the plane's paths span, metres.
    pub margin_m: f64,
}

impl Default for RenderPlan {
    fn default() -> Self {
        RenderPlan {
            samples: 16_384,
            path_bin_m: 1e-3,
            margin_m: 2e-3,
        }
    }
}

/// A record rendered: the engine's input and the render's own error.
#[derive(Debug, Clone)]
pub struct RenderedRecord {
    pub record: SweepRecord,
    /// Per zone, the variance of each rendered TPRF bin (the path tracer's own estimate).
    pub variance: Vec<Vec<f64>>,
}

#[derive(Debug, thiserror::Error)]
pub enum SweepRenderError {
    #[error("record {record} (plane at {distance_m} m): {problem}")]
    Record {
        record: usize,
        distance_m: f64,
        problem: String,
    },
    #[error(transparent)]
    Fit(#[from] SweepError),
}

/// The largest 1 / cos of any direction in the zones: a plane at d sends paths up to 2 d times it.
fn widest_secant(zones: &[ZoneFov]) -> f64 {
    zones
        .iter()
        .flat_map(|z| {
            z.x_rad
                .iter()
                .flat_map(move |x| z.y_rad.iter().map(move |y| (x.tan(), y.tan())))
        })
        .map(|(tx, ty)| (1.0 + tx * tx + ty * ty).sqrt())
        .fold(1.0, f64::max)
}

/// The overrides that make the template this record's scene: eye and light at the distance,
/// the eye's bins covering only the paths a plane at that distance can send.
pub fn record_overrides(distance_m: f64, zones: &[ZoneFov], plan: &RenderPlan) -> Vec<Override> {
    let first_m = 2.0 * distance_m - plan.margin_m;
    let last_m = 2.0 * distance_m * widest_secant(zones) + plan.margin_m;
    let start_m = (first_m / plan.path_bin_m).floor() * plan.path_bin_m;
    let count = ((last_m - start_m) / plan.path_bin_m).ceil() as u64;
    let o = |pointer: &str, value: serde_json::Value| Override {
        pointer: pointer.into(),
        value,
    };
    vec![
        o("/eye/position/2", distance_m.into()),
        o("/lights/0/position/2", distance_m.into()),
        o("/eye/bins/start_m", start_m.into()),
        o("/eye/bins/width_m", plan.path_bin_m.into()),
        o("/eye/bins/count", count.into()),
    ]
}

/// Render one record's scene and pair it with the record's counts and reference.
pub fn render_record(
    index: usize,
    record: &Record,
    zones: &[ZoneFov],
    template: (&Path, &str),
    plan: &RenderPlan,
    seed: u64,
) -> Result<RenderedRecord, SweepRenderError> {
    let bad = |problem: String| SweepRenderError::Record {
        record: index,
        distance_m: record.distance_m,
        problem,
    };
    let overrides = record_overrides(record.distance_m, zones, plan);
    let scene = parse_with_overrides(template.0, template.1, &overrides)
        .map_err(|e| bad(format!("scene: {e}")))?;
    let settings = RenderSettings {
        samples: plan.samples,
        seed,
        max_bounces: 1,
        ..Default::default()
    };
    let (tprf, _) = render(&scene, Method::Path, &settings, &|_| {})
        .map_err(|e| bad(format!("render: {e}")))?;
    if tprf.pixels.count() != record.hists.len() {
        return Err(bad(format!(
            "the scene has {} zones, the record {}",
            tprf.pixels.count(),
            record.hists.len()
        )));
    }
    let LightEnvelope::Sampled(light) =
        reference_envelope(&record.reference, REFERENCE_FLOOR_BINS, 0.0, 1.0)
            .map_err(|e| bad(format!("reference_hist: {e}")))?
    else {
        unreachable!("a reference histogram is a sampled envelope")
    };
    let bins = tprf.axis.count;
    let channels = (0..tprf.pixels.count())
        .map(|z| SweepChannel {
            tprf: tprf.pixel_total(z).to_vec(),
            measured: record.hists[z].clone(),
        })
        .collect();
    let variance = (0..tprf.pixels.count())
        .map(|z| {
            (z * bins..(z + 1) * bins)
                .map(|i| tprf.total_variance_at(i))
                .collect()
        })
        .collect();
    Ok(RenderedRecord {
        record: SweepRecord {
            label: format!("record {index}"),
            value: record.distance_m,
            grid: tprf.axis.in_seconds(),
            channels,
            light,
            geometry: Vec::new(),
        },
        variance,
    })
}

/// Render every record of the sweep (in file order).
pub fn render_sweep(
    sweep: &Sweep,
    template: (&Path, &str),
    plan: &RenderPlan,
) -> Result<Vec<RenderedRecord>, SweepRenderError> {
    sweep
        .records
        .iter()
        .enumerate()
        // A seed per record: the same seed would draw the same directions at every distance
        // (the scene only scales), so the render's noise would not average out over the sweep.
        .map(|(i, r)| render_record(i, r, &sweep.zones, template, plan, i as u64))
        .collect()
}

/// The render's noise against the counts' own, from a second render of the record with another
/// seed: over the return's bins of every zone, the root-mean-square and the largest of
/// |m1 - m2| / sqrt(2 m1), m1 and m2 the fitted expectations through the two renders (their
/// difference has twice the variance of one render's).
pub fn render_noise_ratio(
    index: usize,
    record: &Record,
    zones: &[ZoneFov],
    template: (&Path, &str),
    plan: &RenderPlan,
    first: &SweepRecord,
    scores: &[ChannelScore],
    globals: &Globals,
) -> Result<(f64, f64), SweepRenderError> {
    let mut second = render_record(
        index,
        record,
        zones,
        template,
        plan,
        SECOND_SEED + index as u64,
    )?;
    second.record.label = first.label.clone();
    let (mut sum, mut count, mut worst) = (0.0, 0usize, 0.0f64);
    for s in scores {
        let m2 = expected_counts(
            &second.record,
            s.channel,
            globals,
            (s.gain, s.floor),
            s.model.len(),
        );
        for i in s.return_bins.clone() {
            let z = (s.model[i] - m2[i]).abs() / (2.0 * s.model[i].max(1.0)).sqrt();
            sum += z * z;
            count += 1;
            worst = worst.max(z);
        }
    }
    Ok(((sum / count.max(1) as f64).sqrt(), worst))
}

/// Seeds of the second renders start here (the first use the record's index).
const SECOND_SEED: u64 = 1 << 32;

/// Records with distances in `[min_m, max_m]` (1 nm slack for the file's rounding).
pub fn within(rendered: &[RenderedRecord], min_m: f64, max_m: f64) -> Vec<&SweepRecord> {
    rendered
        .iter()
        .map(|r| &r.record)
        .filter(|r| r.value >= min_m - 1e-9 && r.value <= max_m + 1e-9)
        .collect()
}

/// The render's noise over the counts' Poisson standard deviation on the records checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderNoise {
    pub records: usize,
    pub rms: f64,
    pub max: f64,
}

/// Everything `tprf calibrate tmf8820` fits and scores.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationSettings {
    /// The records the global fit uses and the headline figures score, metres.
    pub min_m: f64,
    pub max_m: f64,
    pub plan: RenderPlan,
    /// The fit's starting point and switches.
    pub start: SweepSettings,
}

/// The fits and scores of one calibration run.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub rendered: Vec<RenderedRecord>,
    /// Fitted on every record in range, scored on the same.
    pub in_sample: Judged,
    /// Fitted on every other record by distance (ranks 0, 2, ...), scored on the rest.
    pub alternate: Judged,
    /// Fitted on the near half of the range, scored on the far half.
    pub far: Judged,
    /// The split point of `far`, metres.
    pub far_split_m: f64,
    /// The records below the range (pile-up), scored under the in-sample globals.
    pub near: Vec<(f64, Vec<ChannelScore>)>,
    /// The render's own error against the counts' Poisson noise (see [`render_noise_ratio`]).
    pub render_noise: RenderNoise,
    /// Wall seconds: rendering every record, the in-sample global fit.
    pub render_seconds: f64,
    pub fit_seconds: f64,
}

/// Render the sweep and fit it: in sample, two held-out splits and the near records apart.
pub fn calibrate_sweep(
    sweep: &Sweep,
    template: (&Path, &str),
    settings: &CalibrationSettings,
) -> Result<Outcome, SweepRenderError> {
    let started = std::time::Instant::now();
    let rendered = render_sweep(sweep, template, &settings.plan)?;
    let render_seconds = started.elapsed().as_secs_f64();
    let mut in_range = within(&rendered, settings.min_m, settings.max_m);
    in_range.sort_by(|a, b| a.value.total_cmp(&b.value));
    let started = std::time::Instant::now();
    let in_sample = fit_and_score(&in_range, &in_range, &settings.start)?;
    let fit_seconds = started.elapsed().as_secs_f64();
    let even: Vec<&SweepRecord> = in_range.iter().step_by(2).copied().collect();
    let odd: Vec<&SweepRecord> = in_range.iter().skip(1).step_by(2).copied().collect();
    let alternate = fit_and_score(&even, &odd, &settings.start)?;
    let far_split_m = 0.5 * (settings.min_m + settings.max_m);
    let (close, distant): (Vec<&SweepRecord>, Vec<&SweepRecord>) =
        in_range.iter().partition(|r| r.value <= far_split_m + 1e-9);
    let far = fit_and_score(&close, &distant, &settings.start)?;
    let near_records: Vec<&SweepRecord> = rendered
        .iter()
        .map(|r| &r.record)
        .filter(|r| r.value < settings.min_m - 1e-9)
        .collect();
    let near = score_records(
        &near_records,
        &in_sample.fit.globals,
        settings.start.return_fraction,
    )
    .into_iter()
    .zip(&near_records)
    .map(|(s, r)| (r.value, s))
    .collect();
    // The render's own error, from second renders of every tenth record in range.
    let (mut rms_sum, mut checked, mut worst) = (0.0, 0usize, 0.0f64);
    for (index, record) in sweep.records.iter().enumerate() {
        let first = &rendered[index].record;
        let Some((_, scores)) = in_sample.scores.iter().find(|(d, _)| *d == first.value) else {
            continue;
        };
        if index % 10 != 0 {
            continue;
        }
        let (rms, max) = render_noise_ratio(
            index,
            record,
            &sweep.zones,
            template,
            &settings.plan,
            first,
            scores,
            &in_sample.fit.globals,
        )?;
        rms_sum += rms * rms;
        checked += 1;
        worst = worst.max(max);
    }
    let render_noise = RenderNoise {
        records: checked,
        rms: (rms_sum / checked.max(1) as f64).sqrt(),
        max: worst,
    };
    Ok(Outcome {
        rendered,
        in_sample,
        alternate,
        far,
        far_split_m,
        near,
        render_noise,
        render_seconds,
        fit_seconds,
    })
}

/// The fit's start for the TMF8820: the preset's width and offsets, moved by where the pulse's
/// peak sits in the reference envelope the preset's offsets were written for (14 bins, the
/// dataset's reference peak) when the response is the fitted pulse, which peaks near 0.
pub fn tmf8820_start(
    bin_width_s: f64,
    zero_offset_bins: &[f64],
    cycles: Option<f64>,
    zone_scales: bool,
    reference_response: bool,
) -> SweepSettings {
    let shift = if reference_response { 0.0 } else { 14.0 };
    SweepSettings {
        bin_width_s,
        offsets_bins: zero_offset_bins.iter().map(|o| o + shift).collect(),
        cycles,
        scale_relative_to: zone_scales.then_some(4),
        response: if reference_response {
            Response::Reference
        } else {
            Response::Parametric(START_PULSE)
        },
        return_fraction: 0.01,
        max_iterations: 50,
        offset_scan_bins: (-3.0, 3.0),
        scan_stride: 8,
        geometry_parameters: 0,
    }
}
