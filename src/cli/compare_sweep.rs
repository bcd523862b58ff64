//! `tprf compare --sweep FILE`: every selected record of the sweep's captures beside its own
//! scene (the template placed at the record's pose and values), each fitted on its own, and
//! each figure tabulated against the swept parameter.

use super::compare::{
    CompareArgs, headline, sensor_for_frame, sensor_of, settings_of, sha256_file, with_bin_width,
};
use super::exit::{FailAs, Failure};
use anyhow::{Context, Result, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;
use tprf::capture::{CaptureData, read_capture};
use tprf::compare::report::{
    CompareReport, HeadlineFigure, ReportProvenance, SweepReport, SweepRow,
};
use tprf::compare::run::{
    RecordOutcome, SceneTemplate, compare_histogram_record, compare_scope_record,
};
use tprf::scene::template::Record;

/// Compare every record the sweep selects; the report, not yet written.
pub(super) fn run(args: &CompareArgs, sweep: &Path, began: Instant) -> Result<CompareReport> {
    let plan = tprf::scene::sweep::load(sweep)
        .map_err(anyhow::Error::from)
        .fail_as(Failure::Input)?;
    let template_text = tprf::scene::read_text(&plan.template)
        .context("the sweep's template")
        .fail_as(Failure::Input)?;
    let parameter = plan.parameter.clone().unwrap_or_else(|| "record".into());
    let mut outcomes: Vec<(f64, RecordOutcome)> = Vec::new();
    let mut sensors = Vec::new();
    let mut first_capture = None;
    for group in &plan.groups {
        let capture = read_capture(&group.capture)
            .map_err(anyhow::Error::from)
            .fail_as(Failure::Verification)?;
        let sensor_name = sensor_of(args, &capture, &group.capture)?;
        let loaded = tprf::sensor::load_sensor(&sensor_name)
            .with_context(|| format!("loading the sensor {sensor_name:?}"))?;
        let provenance = capture
            .manifest
            .as_scope()
            .and_then(|m| m.simulated.clone());
        let settings = settings_of(args, provenance.as_ref());
        // (index, values, pose) of each record, in the capture's order.
        let records: Vec<(u32, BTreeMap<String, f64>, Option<[[f64; 4]; 4]>)> = match &capture.data
        {
            CaptureData::Histogram(h) => h
                .frames
                .iter()
                .map(|f| (f.index, f.parameters.values.clone(), f.parameters.pose))
                .collect(),
            CaptureData::Scope(shots) => shots
                .iter()
                .map(|s| (s.record.index, BTreeMap::new(), None))
                .collect(),
        };
        let listed: Vec<(u32, &BTreeMap<String, f64>)> =
            records.iter().map(|(i, v, _)| (*i, v)).collect();
        let chosen = group
            .records
            .select(&listed)
            .map_err(|e| anyhow!("{}: {}: {e}", plan.file.display(), group.capture.display()))
            .fail_as(Failure::Input)?;
        let bar = ProgressBar::new(chosen.len() as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} records",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        for k in chosen {
            let (index, own, pose) = &records[k];
            let label = format!("{} record {index}", group.capture.display());
            let values = group
                .record_values(own)
                .map_err(|e| anyhow!("{}: {label}: {e}", plan.file.display()))
                .fail_as(Failure::Input)?;
            let record = Record {
                label: &label,
                pose: pose.as_ref(),
                values: &values,
            };
            let text = group
                .scene
                .scene_text(&plan.template, &template_text, &record)
                .map_err(anyhow::Error::from)
                .fail_as(Failure::Input)?;
            let template = SceneTemplate {
                path: &plan.template,
                text: &text,
            };
            let x = values.get(&parameter).copied().unwrap_or(f64::from(*index));
            let outcome = match &capture.data {
                CaptureData::Histogram(h) => {
                    let (sensor, calibrated) = with_bin_width(&loaded.sensor, h.bin_width);
                    let sensor =
                        sensor_for_frame(&sensor, &h.frames[k], args.envelope_from_reference)?;
                    compare_histogram_record(
                        label.clone(),
                        values.clone(),
                        &h.frames[k].zones,
                        h.zone_grid,
                        calibrated,
                        template,
                        &[],
                        &sensor,
                        &settings,
                    )
                }
                CaptureData::Scope(shots) => {
                    let shot = &shots[k];
                    let volts: Vec<f64> =
                        shot.waveform.volts.iter().map(|&v| f64::from(v)).collect();
                    compare_scope_record(
                        label.clone(),
                        values.clone(),
                        format!("CH{}", shot.record.channel),
                        &volts,
                        shot.waveform.t0_s,
                        shot.waveform.dt_s,
                        template,
                        &[],
                        &loaded.sensor,
                        &settings,
                    )
                }
            }
            .with_context(|| label.clone())?;
            outcomes.push((x, outcome));
            bar.inc(1);
        }
        bar.finish_and_clear();
        sensors.push(sensor_name);
        first_capture.get_or_insert((group.capture.clone(), capture, settings));
    }
    let (capture_dir, capture, settings) = first_capture
        .ok_or_else(|| anyhow!("{}: the sweep selects no records", plan.file.display()))?;
    let figure = |label: &str, value: f64, unit: &str| HeadlineFigure {
        label: label.into(),
        value,
        unit: unit.into(),
    };
    let only: Vec<RecordOutcome> = outcomes.iter().map(|(_, o)| o.clone()).collect();
    let head = headline(&only, figure);
    let rows: Vec<SweepRow> = outcomes
        .iter()
        .flat_map(|(x, o)| {
            o.report
                .channels
                .iter()
                .zip(&o.fits)
                .map(move |(c, f)| SweepRow {
                    record: o.report.label.clone(),
                    value: *x,
                    channel: c.name.clone(),
                    metrics: c.metrics,
                    gain: f.gain,
                    floor: f.background,
                })
        })
        .collect();
    let first = &only[0].simulated;
    let render_seconds: f64 = only.iter().map(|o| o.simulated.seconds).sum();
    let provenance = ReportProvenance {
        capture_path: plan
            .groups
            .iter()
            .map(|g| g.capture.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        capture_sha256: sha256_file(&capture_dir.join(tprf::capture::MANIFEST_FILE)),
        capture_kind: capture.manifest.kind().name().into(),
        scene_path: format!("{} (template, per record from {})", plan.template.display(), plan.file.display()),
        scene_sha256: first.scene_sha256.clone(),
        sensor: sensors.join(", "),
        method: settings.method.name().into(),
        effort: format!("{} samples per pixel, seed {}", first.samples, first.seed),
        render_error: "per record: see each channel's warnings when the render's noise is not small against the record's".into(),
        left_out: first.tprf.left_out.note.clone(),
        noise_model: match capture.data {
            CaptureData::Scope(_) => "Gaussian, sigma estimated from each record's own baseline",
            CaptureData::Histogram(_) => "Poisson (deviance)",
        }
        .into(),
        render_seconds,
        compare_seconds: began.elapsed().as_secs_f64(),
        created_utc: tprf::capture::utc_now_rfc3339(),
    };
    let mut report = CompareReport::new(
        format!(
            "{}: {} records against {}",
            plan.file.display(),
            only.len(),
            plan.template.display()
        ),
        provenance,
    );
    report.headline = head.clone();
    report.warnings.push(
        "each record's gain, floor and offset are fitted on its own here; the parameters of the sensor unit (bin width, zone offsets, response) fitted once across a sweep are what `tprf calibrate tmf8820` does for the TMF8820 plane sweep".into(),
    );
    for o in &only {
        for c in &o.report.channels {
            for w in &c.warnings {
                report
                    .warnings
                    .push(format!("{} {}: {w}", o.report.label, c.name));
            }
        }
    }
    report.sweep = Some(SweepReport {
        parameter: parameter.clone(),
        parameter_unit: if parameter.ends_with("_m") {
            "m".into()
        } else {
            String::new()
        },
        rows,
        global: Vec::new(),
        summary: head,
        held_out: None,
        apart: Vec::new(),
    });
    report.records = only.into_iter().map(|o| o.report).collect();
    Ok(report)
}
