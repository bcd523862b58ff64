//! `tprf compare --sweep FILE` on histogram captures: every record rendered through its own
//! scene, then the sensor unit (bin width, per-zone offsets and time scales, pile-up, the
//! response) fitted once across the sweep from the sensor model's own calibration as the
//! start, per record only gain and floor; scored in sample and on records the fit did not see.

use super::compare::{CompareArgs, with_bin_width};
use super::compare_sweep::{Planned, Sweep, records_bar};
use super::compare_sweep_geometry::Geometry;
use super::exit::{FailAs, Failure};
use anyhow::{Context, Result, anyhow};
use std::time::Instant;
use tprf::capture::{CaptureData, HistogramCapture};
use tprf::compare::expected::RecordBins;
use tprf::compare::report::{
    CompareReport, HeadlineFigure, NamedCurve, RecordReport, ReportAxis, SweepReport, SweepRow,
};
use tprf::compare::run::{CompareSettings, SceneTemplate, Simulated, render_for_record};
use tprf::compare::sweep::{
    ChannelScore, Globals, SweepChannel, SweepRecord, channel_template, score_records,
};
use tprf::compare::unit_fit::{HeldOut, UnitResponse, envelope_in_bins, fit_unit, unit_start};
use tprf::compare::unit_report::{
    FigureNames, channel_report, held_out_report, named_global_parameters, summary_figures,
};
use tprf::sensor::Readout;
use tprf::sensor::light::{SampledEnvelope, reference_samples};
use tprf::tprf::TimeAxis;

/// Bins at the start of a reference histogram the pulse has not reached (its floor), as the
/// TMF8820 preset's mean envelope was made.
const REFERENCE_FLOOR_BINS: usize = 10;

/// Renders of a sweep that fits its geometry: at the start, then again at the geometry the first
/// fit found (the shifts are linearised, so the second pass checks and refines the first).
const GEOMETRY_PASSES: usize = 2;

/// Records shown in full in the report: the nearest, middle and farthest by the parameter (the
/// table has every record; three keep report.json small).
const SHOWN_RECORDS: usize = 3;

/// A record rendered for the unit fit: the fit's input and the render it came from.
struct Rendered {
    record: SweepRecord,
    simulated: Simulated,
    /// The rendered bins the record keeps: from the first to the last that any zone reached.
    kept: std::ops::Range<usize>,
    /// The relative standard error of each zone's rendered window total.
    relative_error: Vec<f64>,
}

pub(super) fn run(args: &CompareArgs, sweep: &Sweep, began: Instant) -> Result<CompareReport> {
    let first_group = &sweep.groups[sweep.records[0].group];
    if let Some(other) = sweep
        .groups
        .iter()
        .find(|g| g.sensor_name != first_group.sensor_name)
    {
        return Err(anyhow!(
            "{}: a unit fit needs one sensor model across the sweep, but the captures name {:?} and {:?}: give --sensor, or --per-record",
            sweep.plan.file.display(),
            first_group.sensor_name,
            other.sensor_name
        ))
        .fail_as(Failure::Input);
    }
    let response = match args.unit_response {
        super::compare::UnitResponseArg::Fitted => UnitResponse::Fitted,
        super::compare::UnitResponseArg::Reference => UnitResponse::Reference,
    };
    let held_out = match args.held_out {
        super::compare::HeldOutArg::None => HeldOut::None,
        super::compare::HeldOutArg::Alternate => HeldOut::Alternate,
        super::compare::HeldOutArg::Far => HeldOut::Far,
    };
    let first_h = histogram_of(sweep, &sweep.records[0])?;
    let zones = first_h.frames[sweep.records[0].k].zones.len();
    let (sensor, calibrated) = with_bin_width(&first_group.sensor, first_h.bin_width);
    let centre = centre_zone(first_h.zone_grid, zones);
    let mut start = unit_start(&sensor, zones, centre, response)
        .map_err(|e| anyhow!("{}: {e}", first_group.sensor_name))
        .fail_as(Failure::Input)?;
    start.offset_scan_bins = (-args.max_offset_bins, args.max_offset_bins);
    let render_began = Instant::now();
    let mut geometry = Geometry::of(sweep).fail_as(Failure::Input)?;
    let passes = if geometry.is_some() {
        GEOMETRY_PASSES
    } else {
        1
    };
    let mut texts: Vec<String> = match &geometry {
        Some(g) => sweep
            .records
            .iter()
            .map(|p| g.scene_text(sweep, p, &g.values))
            .collect::<Result<_>>()?,
        None => sweep.records.iter().map(|p| p.scene_text.clone()).collect(),
    };
    let mut rendered: Vec<Rendered> = Vec::new();
    let mut geometry_steps: Vec<f64> = Vec::new();
    for pass in 0..passes {
        let what = if passes > 1 {
            format!("records rendered (geometry pass {} of {passes})", pass + 1)
        } else {
            "records rendered".into()
        };
        let bar = records_bar(sweep.records.len(), &what);
        rendered.clear();
        for (ordinal, (p, text)) in sweep.records.iter().zip(&texts).enumerate() {
            rendered.push(
                render_one(sweep, p, text, ordinal, response).with_context(|| p.label.clone())?,
            );
            bar.inc(1);
        }
        bar.finish_and_clear();
        let Some(g) = geometry.as_mut() else {
            break;
        };
        let paths = sweep
            .records
            .iter()
            .map(|p| g.zone_paths(sweep, p).with_context(|| p.label.clone()))
            .collect::<Result<Vec<_>>>()?;
        let fitted: Vec<bool> = sweep.records.iter().map(|p| !p.apart).collect();
        let mut records: Vec<&mut SweepRecord> =
            rendered.iter_mut().map(|r| &mut r.record).collect();
        let scales = start.scale_relative_to.is_some();
        start.geometry_parameters = g.linearise(&mut records, &paths, &fitted, scales);
        // Nothing to fit: the renders at the start are final.
        if pass + 1 == passes || start.geometry_parameters == 0 {
            break;
        }
        // An intermediate pass: fit, move the geometry, render again there.
        let sorted: Vec<&SweepRecord> = rendered
            .iter()
            .zip(&sweep.records)
            .filter(|(_, p)| !p.apart)
            .map(|(r, _)| &r.record)
            .collect();
        let outcome = fit_unit(&sorted, &start, HeldOut::None)
            .map_err(|e| anyhow!("{}: the unit fit: {e}", sweep.plan.file.display()))?;
        geometry_steps.push(g.step(&outcome.in_sample.fit));
        texts = sweep
            .records
            .iter()
            .map(|p| g.scene_text(sweep, p, &g.values))
            .collect::<Result<Vec<_>>>()?;
    }
    let render_seconds = render_began.elapsed().as_secs_f64();
    if let Some((r, p)) = rendered
        .iter()
        .zip(&sweep.records)
        .find(|(r, _)| r.record.channels.len() != zones)
    {
        return Err(anyhow!(
            "{}: has {} zones, the sweep's first record {zones}: a unit fit needs one zone layout",
            p.label,
            r.record.channels.len()
        ))
        .fail_as(Failure::Input);
    }
    // Sorted by the parameter, as the fit sorts them, so that its scores pair with these.
    let mut order: Vec<usize> = (0..rendered.len())
        .filter(|&i| !sweep.records[i].apart)
        .collect();
    order.sort_by(|&a, &b| {
        rendered[a]
            .record
            .value
            .total_cmp(&rendered[b].record.value)
    });
    let sorted: Vec<&SweepRecord> = order.iter().map(|&i| &rendered[i].record).collect();
    let fit_began = Instant::now();
    let outcome = fit_unit(&sorted, &start, held_out)
        .map_err(|e| anyhow!("{}: the unit fit: {e}", sweep.plan.file.display()))?;
    let fit_seconds = fit_began.elapsed().as_secs_f64();
    let fit = &outcome.in_sample.fit;
    let names = FigureNames {
        apart: centre.map(|c| (c, format!("centre zone (zone {})", c + 1))),
        all: "all zones".into(),
        channel: |c| format!("zone {}", c + 1),
    };
    let zone_name = |c: usize| format!("zone {}", c + 1);
    let rows: Vec<SweepRow> = outcome
        .in_sample
        .scores
        .iter()
        .zip(&sorted)
        .flat_map(|((value, scores), record)| {
            scores.iter().map(move |s| SweepRow {
                record: record.label.clone(),
                value: *value,
                channel: zone_name(s.channel),
                metrics: s.metrics,
                gain: s.gain,
                floor: s.floor,
            })
        })
        .collect();
    // The records scored apart, under the unit fitted on the others.
    let mut apart_order: Vec<usize> = (0..rendered.len())
        .filter(|&i| sweep.records[i].apart)
        .collect();
    apart_order.sort_by(|&a, &b| {
        rendered[a]
            .record
            .value
            .total_cmp(&rendered[b].record.value)
    });
    let apart_records: Vec<&SweepRecord> =
        apart_order.iter().map(|&i| &rendered[i].record).collect();
    let apart_scores: Vec<(f64, Vec<ChannelScore>)> =
        score_records(&apart_records, &fit.globals, start.return_fraction)
            .into_iter()
            .zip(&apart_records)
            .map(|(s, r)| (r.value, s))
            .collect();
    let mut rows = rows;
    rows.extend(
        apart_scores
            .iter()
            .zip(&apart_records)
            .flat_map(|((value, scores), record)| {
                scores.iter().map(move |s| SweepRow {
                    record: format!("{} (scored apart)", record.label),
                    value: *value,
                    channel: zone_name(s.channel),
                    metrics: s.metrics,
                    gain: s.gain,
                    floor: s.floor,
                })
            }),
    );
    let mut apart = if apart_scores.is_empty() {
        Vec::new()
    } else {
        summary_figures(&apart_scores, &names)
    };
    for f in &mut apart {
        f.label = format!(
            "scored apart ({} records): {}",
            apart_records.len(),
            f.label
        );
    }
    let summary = summary_figures(&outcome.in_sample.scores, &names);
    let mut head = summary.clone();
    let figure = |label: String, value: f64, unit: &str| HeadlineFigure {
        label,
        value,
        unit: unit.into(),
    };
    head.push(figure(
        "fitted bin width".into(),
        fit.globals.bin_width_s * 1e12,
        "ps",
    ));
    head.push(figure(
        "deviance per dof".into(),
        fit.deviance / fit.dof.max(1) as f64,
        "",
    ));
    let held_out_section = outcome.held_out.as_ref().map(|(how, split, judged)| {
        let all = tprf::compare::unit_fit::figures(&judged.scores, None);
        head.push(figure(
            format!("held out ({}): all zones median |peak error|", how.name()),
            all.abs_peak_error_median,
            "bins",
        ));
        head.push(figure(
            format!("held out ({}): all zones median Pearson r", how.name()),
            all.pearson_r_median,
            "",
        ));
        held_out_report(judged, split.clone(), &names)
    });
    if !apart_scores.is_empty() {
        let all = tprf::compare::unit_fit::figures(&apart_scores, None);
        head.push(figure(
            "scored apart: all zones median |peak error|".into(),
            all.abs_peak_error_median,
            "bins",
        ));
        head.push(figure(
            "scored apart: all zones median Pearson r".into(),
            all.pearson_r_median,
            "",
        ));
    }
    let mut errors: Vec<f64> = rendered
        .iter()
        .flat_map(|r| r.relative_error.iter().copied())
        .filter(|e| e.is_finite())
        .collect();
    let (median_error, worst_error) = (
        tprf::compare::unit_fit::median_p90(&mut errors).0,
        errors.iter().copied().fold(0.0, f64::max),
    );
    let first = &rendered[0].simulated;
    let provenance = sweep.provenance(
        first_group,
        first,
        format!(
            "{} samples per pixel, seed {} + the record's position in the sweep",
            first.samples, first.seed
        ),
        format!(
            "relative standard error of each zone's rendered window total: median {:.3}%, largest {:.3}% ({} records x {zones} zones)",
            100.0 * median_error,
            100.0 * worst_error,
            rendered.len()
        ),
        render_seconds,
        began,
    );
    let mut report = CompareReport::new(
        format!(
            "{}: the sensor unit fitted across {} records against {}",
            sweep.plan.file.display(),
            sorted.len(),
            sweep.plan.template.display()
        ),
        provenance,
    );
    report.headline = head;
    report.warnings.push(format!(
        "the sensor unit (bin width, zone offsets and time scales, pile-up, the response: {}) is fitted once across the sweep, starting from {}'s calibration; per record only gain and floor (--per-record fits each record on its own); render {render_seconds:.1} s, fits {fit_seconds:.1} s",
        match response {
            UnitResponse::Fitted => "one pulse shape",
            UnitResponse::Reference => "each record's own reference envelope",
        },
        first_group.sensor_name
    ));
    if !calibrated {
        report.warnings.push(
            "the capture's bin width is uncalibrated: the start is the sensor model's; the fitted width is in the headline".into(),
        );
    }
    report.warnings.extend(fit.warnings.iter().cloned());
    if let Some((how, _, judged)) = &outcome.held_out {
        report.warnings.extend(
            judged
                .fit
                .warnings
                .iter()
                .map(|w| format!("held-out fit ({}): {w}", how.name())),
        );
    }
    let mut global = named_global_parameters(fit, names.channel);
    let geometry_report = geometry.as_ref().and_then(|g| g.report(fit));
    if let Some(g) = geometry.as_mut() {
        // The fitted directions' own rows give way to the parameters they move.
        global.truncate(global.len() - fit.globals.geometry.len());
        let last_step = g.step(fit);
        global.extend(g.report_rows(fit));
        report.warnings.extend(g.notes());
        let steps: Vec<String> = geometry_steps
            .iter()
            .chain([&last_step])
            .map(|s| format!("{s:.2}"))
            .collect();
        report.warnings.push(format!(
            "geometry: {} render passes; the largest step of a fitted direction in each pass, in its standard errors: {} (the shifts are linearised at each pass's render: a last step well under 1 means the passes agree)",
            geometry_steps.len() + 1,
            steps.join(", ")
        ));
        if g.capped > 0 {
            report.warnings.push(format!(
                "geometry: {} steps were longer than a pass may take and were cut to it: the geometry is far from its start or poorly determined",
                g.capped
            ));
        }
        if last_step > 1.0 {
            report.warnings.push(format!(
                "geometry: the last pass still moved a direction by {last_step:.1} standard errors: the geometry has not settled; its values are the linearised estimate"
            ));
        }
    }
    report.sweep = Some(SweepReport {
        parameter: sweep.parameter.clone(),
        parameter_unit: sweep.parameter_unit(),
        rows,
        global,
        summary,
        held_out: held_out_section,
        apart,
        geometry: geometry_report,
    });
    for rank in shown_ranks(sorted.len()) {
        let index = order[rank];
        let planned = &sweep.records[index];
        let (_, scores) = &outcome.in_sample.scores[rank];
        report.records.push(record_report(
            &rendered[index],
            planned,
            scores,
            &fit.globals,
            first_h.zone_grid,
            calibrated,
        ));
    }
    Ok(report)
}

/// The histogram capture a planned record comes from.
fn histogram_of<'a>(sweep: &'a Sweep, p: &Planned) -> Result<&'a HistogramCapture> {
    match &sweep.groups[p.group].capture.data {
        CaptureData::Histogram(h) => Ok(h),
        CaptureData::Scope(_) => Err(anyhow!("{}: a scope record in a unit fit", p.label)),
    }
}

/// Render one record over the window its bins can see, as the fit's input.
fn render_one(
    sweep: &Sweep,
    p: &Planned,
    scene_text: &str,
    ordinal: usize,
    response: UnitResponse,
) -> Result<Rendered> {
    let group = &sweep.groups[p.group];
    let h = histogram_of(sweep, p)?;
    let frame = &h.frames[p.k];
    let (sensor, _) = with_bin_width(&group.sensor, h.bin_width);
    let Readout::Histogram {
        start_s,
        bin_width_s,
        bins,
        ..
    } = sensor.readout
    else {
        return Err(anyhow!(
            "the sensor {:?} is not a histogram sensor: a unit fit needs counts in bins",
            group.sensor_name
        ))
        .fail_as(Failure::Input);
    };
    if let Some(z) = frame.zones.iter().position(|z| z.len() != bins) {
        return Err(anyhow!(
            "zone {} has {} bins; the sensor reads {bins}",
            z + 1,
            frame.zones[z].len()
        ))
        .fail_as(Failure::Input);
    }
    let settings = CompareSettings {
        seed_offset: ordinal as u64,
        ..group.settings.clone()
    };
    let record_bins = RecordBins {
        start_s,
        width_s: bin_width_s,
        bins,
    };
    let template = SceneTemplate {
        path: &sweep.plan.template,
        text: scene_text,
    };
    let simulated = render_for_record(template, &[], &sensor, &record_bins, &settings)?;
    let tprf = &simulated.tprf;
    if tprf.pixels.count() != frame.zones.len() {
        return Err(anyhow!(
            "the record has {} zones, its scene {} pixels",
            frame.zones.len(),
            tprf.pixels.count()
        ))
        .fail_as(Failure::Input);
    }
    let light = match response {
        // Not read: the fitted pulse is the response.
        UnitResponse::Fitted => SampledEnvelope::new(0.0, 1.0, &[1.0])?,
        UnitResponse::Reference => match &frame.reference {
            Some(reference) => reference_samples(reference, REFERENCE_FLOOR_BINS, 0.0, 1.0)
                .context("its reference channel")?,
            None => envelope_in_bins(&sensor.light, bin_width_s).ok_or_else(|| {
                anyhow!("the sensor's light envelope cannot be put on the bin scale")
            })?,
        },
    };
    // The window is the record's whole span at any offset the fit may try; the fit's cost grows
    // with the bins it carries, so only those any zone's light reached are kept (exactly: the
    // others hold no energy).
    let reached = |k: &usize| (0..tprf.pixels.count()).any(|z| tprf.pixel_total(z)[*k] != 0.0);
    let first = (0..tprf.axis.count).find(reached).unwrap_or(0);
    let last = (0..tprf.axis.count)
        .rev()
        .find(reached)
        .map_or(first + 1, |k| k + 1);
    let kept = first..last;
    let axis = tprf.axis.in_seconds();
    let grid = TimeAxis::from_seconds(
        axis.start_s() + first as f64 * axis.width_s(),
        axis.width_s(),
        kept.len(),
    );
    let channels: Vec<SweepChannel> = (0..tprf.pixels.count())
        .map(|z| SweepChannel {
            tprf: tprf.pixel_total(z)[kept.clone()].to_vec(),
            measured: frame.zones[z].clone(),
        })
        .collect();
    let relative_error = (0..tprf.pixels.count())
        .map(|z| {
            let total: f64 = tprf.pixel_total(z).iter().sum();
            tprf.pixel_sum_variance[z].sqrt() / total
        })
        .collect();
    Ok(Rendered {
        record: SweepRecord {
            label: p.label.clone(),
            value: p.x,
            grid,
            channels,
            light,
            geometry: Vec::new(),
        },
        simulated,
        kept,
        relative_error,
    })
}

/// The middle zone of a grid with an odd number of rows and columns (the sensor's axis).
fn centre_zone(grid: Option<[usize; 2]>, zones: usize) -> Option<usize> {
    match grid {
        Some([rows, columns]) if rows % 2 == 1 && columns % 2 == 1 && rows * columns == zones => {
            Some((rows / 2) * columns + columns / 2)
        }
        _ => None,
    }
}

/// The ranks (in parameter order) of the records shown in full: first, middle, last.
fn shown_ranks(count: usize) -> Vec<usize> {
    let mut ranks: Vec<usize> = match count {
        0 => Vec::new(),
        n if n <= SHOWN_RECORDS => (0..n).collect(),
        n => vec![0, n / 2, n - 1],
    };
    ranks.dedup();
    ranks
}

/// One record in full: every zone's counts, fit, deviance residuals and, under the fit, each
/// bounce's share through the fitted unit (before pile-up, which does not split by bounce).
fn record_report(
    rendered: &Rendered,
    planned: &Planned,
    scores: &[ChannelScore],
    globals: &Globals,
    grid: Option<[usize; 2]>,
    calibrated: bool,
) -> RecordReport {
    let tprf = &rendered.simulated.tprf;
    // One copy of the record whose channel under study takes each layer in turn (the model of
    // a channel reads only that channel), instead of a copy per layer and zone.
    let mut one = rendered.record.clone();
    let channels = scores
        .iter()
        .map(|s| {
            let bins = s.model.len();
            let layers = (0..tprf.layer_count())
                .filter(|&l| tprf.pixel_layer(l, s.channel).iter().any(|&v| v != 0.0))
                .map(|l| {
                    one.channels[s.channel].tprf =
                        tprf.pixel_layer(l, s.channel)[rendered.kept.clone()].to_vec();
                    let values = channel_template(&one, s.channel, globals, bins)
                        .into_iter()
                        .map(|v| s.gain * v)
                        .collect();
                    let name = if l == tprf.beyond_layer() {
                        format!("more than {} bounces (before pile-up)", tprf.max_bounce)
                    } else {
                        format!("bounce {l} (before pile-up)")
                    };
                    NamedCurve { name, values }
                })
                .collect();
            channel_report(
                &rendered.record,
                s,
                format!("zone {}", s.channel + 1),
                grid.map(|[_, columns]| [s.channel / columns, s.channel % columns]),
                ReportAxis {
                    start_s: 0.0,
                    width_s: globals.bin_width_s,
                    calibrated,
                },
                layers,
            )
        })
        .collect();
    RecordReport {
        label: planned.label.clone(),
        parameters: planned.values.clone(),
        channels,
    }
}
