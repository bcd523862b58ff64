//! `tprf compare --sweep FILE`: the sweep file's captures and records planned (each record's
//! scene from the template at the record's pose and values), then compared either with the
//! sensor unit fitted once across the sweep (histogram captures, the default; see
//! [`super::compare_sweep_unit`]) or each record fitted on its own (`--per-record`, and every
//! scope sweep), each figure tabulated against the swept parameter.

use super::compare::{
    CompareArgs, headline, sensor_for_frame, sensor_of, settings_of, sha256_file, with_bin_width,
};
use super::exit::{FailAs, Failure};
use anyhow::{Context, Result, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;
use tprf::capture::{Capture, CaptureData, read_capture};
use tprf::compare::report::{
    CompareReport, HeadlineFigure, ReportProvenance, SweepReport, SweepRow,
};
use tprf::compare::run::{
    CompareSettings, RecordOutcome, SceneTemplate, Simulated, compare_histogram_record,
    compare_scope_record,
};
use tprf::scene::sweep::SweepPlan;
use tprf::scene::template::Record;

/// One capture of the sweep, read, with the sensor model and settings its records go through.
pub(super) struct Group {
    pub capture_dir: PathBuf,
    pub capture: Capture,
    pub sensor_name: String,
    pub sensor: tprf::sensor::Sensor,
    pub settings: CompareSettings,
}

/// One record the sweep selects: where it is, its values and its own scene text.
pub(super) struct Planned {
    pub group: usize,
    /// The record's position in its capture (frame or shot).
    pub k: usize,
    pub label: String,
    pub values: BTreeMap<String, f64>,
    /// The swept parameter's value (the record's index when the parameter is not set).
    pub x: f64,
    pub scene_text: String,
    /// The pose the record carries (sensor to world), if any.
    pub pose: Option<[[f64; 4]; 4]>,
    /// Scored under the unit fitted on the others, not fitted itself (the sweep's
    /// `scored_apart`).
    pub apart: bool,
}

/// The sweep file read and every record it selects planned.
pub(super) struct Sweep {
    pub plan: SweepPlan,
    /// The swept parameter's name ("record" when the sweep names none).
    pub parameter: String,
    pub groups: Vec<Group>,
    pub records: Vec<Planned>,
}

impl Sweep {
    pub fn template<'a>(&'a self, record: &'a Planned) -> SceneTemplate<'a> {
        SceneTemplate {
            path: &self.plan.template,
            text: &record.scene_text,
        }
    }

    /// The parameter's unit, from its name's suffix.
    pub fn parameter_unit(&self) -> String {
        if self.parameter.ends_with("_m") {
            "m".into()
        } else {
            String::new()
        }
    }

    /// Every capture's path, for the report.
    pub fn capture_paths(&self) -> String {
        self.plan
            .groups
            .iter()
            .map(|g| g.capture.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    }

    pub fn sensor_names(&self) -> String {
        self.groups
            .iter()
            .map(|g| g.sensor_name.clone())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The report's provenance: what both ways of comparing a sweep share, with the render's
    /// effort and error as each states them (`first` is the first record's render).
    pub fn provenance(
        &self,
        group: &Group,
        first: &Simulated,
        effort: String,
        render_error: String,
        render_seconds: f64,
        began: Instant,
    ) -> ReportProvenance {
        ReportProvenance {
            capture_path: self.capture_paths(),
            capture_sha256: sha256_file(&group.capture_dir.join(tprf::capture::MANIFEST_FILE)),
            capture_kind: group.capture.manifest.kind().name().into(),
            scene_path: self.scene_path(),
            scene_sha256: first.scene_sha256.clone(),
            sensor: self.sensor_names(),
            method: super::compare::method_names(std::iter::once(first.method)),
            effort,
            render_error,
            left_out: first.tprf.left_out.note.clone(),
            noise_model: match group.capture.data {
                CaptureData::Scope(_) => {
                    "Gaussian, sigma estimated from each record's own baseline"
                }
                CaptureData::Histogram(_) => "Poisson (deviance)",
            }
            .into(),
            render_seconds,
            compare_seconds: began.elapsed().as_secs_f64(),
            created_utc: tprf::capture::utc_now_rfc3339(),
        }
    }

    /// The scene's path as the report names it.
    pub fn scene_path(&self) -> String {
        format!(
            "{} (template, per record from {})",
            self.plan.template.display(),
            self.plan.file.display()
        )
    }
}

/// Compare every record the sweep selects; the report, not yet written.
pub(super) fn run(
    args: &CompareArgs,
    sweep_file: &std::path::Path,
    began: Instant,
) -> Result<CompareReport> {
    let sweep = if sweep_file.is_dir() {
        plan_folder(args, sweep_file)?
    } else {
        if let Some(scene) = &args.scene {
            return Err(anyhow!(
                "--scene {}: a sweep file names its own template; --scene goes with a folder of captures",
                scene.display()
            ))
            .fail_as(Failure::Input);
        }
        let plan = tprf::scene::sweep::load(sweep_file)
            .map_err(anyhow::Error::from)
            .fail_as(Failure::Input)?;
        let template_text = tprf::scene::read_text(&plan.template)
            .context("the sweep's template")
            .fail_as(Failure::Input)?;
        plan_records(args, plan, &template_text, false)?
    };
    let scope_groups = sweep
        .groups
        .iter()
        .filter(|g| matches!(g.capture.data, CaptureData::Scope(_)))
        .count();
    if args.per_record || scope_groups > 0 {
        let mut report = per_record(args, &sweep, began)?;
        if !args.per_record {
            report.warnings.insert(
                0,
                format!("{scope_groups} of the sweep's captures are scope captures: a sensor unit is fitted across histogram sweeps only, so every record here is fitted on its own"),
            );
        }
        return Ok(report);
    }
    super::compare_sweep_unit::run(args, &sweep, began)
}

/// A folder of capture bundles as a sweep: every record of every bundle (its subfolders holding
/// a capture.json, in name order) against one scene (`--scene`, or the scene the captures'
/// simulation records), each record's eye at its pose when every record of its capture has
/// one (with the point lights the template puts at the eye); the swept parameter is a value every record carries (the first by name), else the
/// record's index. What a folder cannot say (overrides, which lights ride with a pose, geometry
/// to fit) needs a sweep file.
fn plan_folder(args: &CompareArgs, dir: &std::path::Path) -> Result<Sweep> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the folder of captures", dir.display()))
        .fail_as(Failure::Input)?;
    let mut captures = Vec::new();
    for entry in entries {
        let entry = entry.with_context(|| format!("{}: cannot list", dir.display()))?;
        let path = entry.path();
        let kind = entry
            .file_type()
            .with_context(|| format!("{}: cannot stat", path.display()))?;
        if kind.is_symlink() {
            return Err(anyhow!(
                "{}: a link in a folder of captures (each bundle must be a folder inside it)",
                path.display()
            ))
            .fail_as(Failure::Input);
        }
        if kind.is_dir() && path.join(tprf::capture::MANIFEST_FILE).exists() {
            captures.push(path);
        }
    }
    captures.sort();
    if captures.is_empty() {
        return Err(anyhow!(
            "{}: no capture bundles here (folders holding {}); give a folder of captures or a sweep file",
            dir.display(),
            tprf::capture::MANIFEST_FILE
        ))
        .fail_as(Failure::Input);
    }
    let (template, template_text) = match &args.scene {
        Some(scene) => {
            let text = tprf::scene::read_text(scene).fail_as(Failure::Input)?;
            (scene.clone(), text)
        }
        None => {
            let first = read_capture(&captures[0])
                .map_err(anyhow::Error::from)
                .fail_as(Failure::Verification)?;
            let provenance = first.manifest.as_scope().and_then(|m| m.simulated.clone());
            super::compare::scene_of(args, provenance.as_ref())
                .with_context(|| format!("{}: the folder's first capture", captures[0].display()))?
        }
    };
    // A point light the template puts at the eye rides with it when a record's pose moves it
    // (a co-located emitter, as in a time-of-flight sensor).
    let scene = tprf::scene::parse(&template, &template_text).fail_as(Failure::Input)?;
    let lights_at_eye: Vec<usize> = scene
        .lights
        .iter()
        .enumerate()
        .filter(|(_, l)| match l {
            tprf::scene::Light::Point { position, .. }
            | tprf::scene::Light::Laser { position, .. } => {
                (*position - scene.eye.position).length() <= 1e-9 * (1.0 + position.length())
            }
            _ => false,
        })
        .map(|(i, _)| i)
        .collect();
    let plan = SweepPlan {
        file: dir.to_path_buf(),
        description: format!("the captures in {}", dir.display()),
        template,
        parameter: None,
        groups: captures
            .into_iter()
            .map(|capture| tprf::scene::sweep::SweepGroup {
                capture,
                records: tprf::scene::sweep::RecordSelection::All,
                scored_apart: None,
                scene: tprf::scene::template::RecordTemplate {
                    lights_at_eye: lights_at_eye.clone(),
                    ..Default::default()
                },
                values: BTreeMap::new(),
            })
            .collect(),
        geometry: None,
    };
    plan_records(args, plan, &template_text, true)
}

/// Read the plan's captures and select its records. `from_folder`: the plan was made from a
/// folder, so each capture's records are placed at their poses when all have one, and the swept
/// parameter is a value every record carries.
fn plan_records(
    args: &CompareArgs,
    mut plan: SweepPlan,
    template_text: &str,
    from_folder: bool,
) -> Result<Sweep> {
    if from_folder {
        let mut shared: Option<std::collections::BTreeSet<String>> = None;
        for group in &mut plan.groups {
            let capture = read_capture(&group.capture)
                .map_err(anyhow::Error::from)
                .fail_as(Failure::Verification)?;
            if let CaptureData::Histogram(h) = &capture.data {
                group.scene.pose_from_record =
                    !h.frames.is_empty() && h.frames.iter().all(|f| f.parameters.pose.is_some());
                for f in &h.frames {
                    let names: std::collections::BTreeSet<String> =
                        f.parameters.values.keys().cloned().collect();
                    shared = Some(match shared {
                        None => names,
                        Some(s) => s.intersection(&names).cloned().collect(),
                    });
                }
            } else {
                shared = Some(Default::default());
            }
        }
        plan.parameter = shared.and_then(|s| s.into_iter().next());
    }
    let parameter = plan.parameter.clone().unwrap_or_else(|| "record".into());
    let mut groups = Vec::new();
    let mut records = Vec::new();
    for (g, group) in plan.groups.iter().enumerate() {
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
        let listed: Vec<(u32, BTreeMap<String, f64>, Option<[[f64; 4]; 4]>)> = match &capture.data {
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
        let by_index: Vec<(u32, &BTreeMap<String, f64>)> =
            listed.iter().map(|(i, v, _)| (*i, v)).collect();
        let chosen = group
            .records
            .select(&by_index)
            .map_err(|e| anyhow!("{}: {}: {e}", plan.file.display(), group.capture.display()))
            .fail_as(Failure::Input)?;
        let apart = match &group.scored_apart {
            None => Vec::new(),
            Some(selection) => selection
                .select(&by_index)
                .map_err(|e| {
                    anyhow!(
                        "{}: {}: scored_apart: {e}",
                        plan.file.display(),
                        group.capture.display()
                    )
                })
                .fail_as(Failure::Input)?,
        };
        if let Some(k) = apart.iter().find(|k| chosen.contains(k)) {
            return Err(anyhow!(
                "{}: {}: record {} is selected both by `records` and by `scored_apart`",
                plan.file.display(),
                group.capture.display(),
                listed[*k].0
            ))
            .fail_as(Failure::Input);
        }
        let marked = chosen
            .into_iter()
            .map(|k| (k, false))
            .chain(apart.into_iter().map(|k| (k, true)));
        for (k, apart) in marked {
            let (index, own, pose) = &listed[k];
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
            let scene_text = group
                .scene
                .scene_text(&plan.template, template_text, &record)
                .map_err(anyhow::Error::from)
                .fail_as(Failure::Input)?;
            let x = values.get(&parameter).copied().unwrap_or(f64::from(*index));
            records.push(Planned {
                group: g,
                k,
                label,
                values,
                x,
                scene_text,
                pose: *pose,
                apart,
            });
        }
        groups.push(Group {
            capture_dir: group.capture.clone(),
            capture,
            sensor_name,
            sensor: loaded.sensor,
            settings,
        });
    }
    if records.is_empty() {
        return Err(anyhow!(
            "{}: the sweep selects no records",
            plan.file.display()
        ))
        .fail_as(Failure::Input);
    }
    Ok(Sweep {
        plan,
        parameter,
        groups,
        records,
    })
}

/// A progress bar over the sweep's records.
pub(super) fn records_bar(count: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(count as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} {what}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Every record fitted on its own: gain, floor and offset per channel and record.
fn per_record(args: &CompareArgs, sweep: &Sweep, began: Instant) -> Result<CompareReport> {
    let bar = records_bar(sweep.records.len(), "records");
    let mut outcomes: Vec<(f64, RecordOutcome)> = Vec::new();
    let skipped = sweep.records.iter().filter(|p| p.apart).count();
    for p in sweep.records.iter().filter(|p| !p.apart) {
        let group = &sweep.groups[p.group];
        let template = sweep.template(p);
        let outcome = match &group.capture.data {
            CaptureData::Histogram(h) => {
                let (sensor, calibrated) = with_bin_width(&group.sensor, h.bin_width);
                let sensor =
                    sensor_for_frame(&sensor, &h.frames[p.k], args.envelope_from_reference)?;
                compare_histogram_record(
                    p.label.clone(),
                    p.values.clone(),
                    &h.frames[p.k].zones,
                    h.zone_grid,
                    calibrated,
                    template,
                    &[],
                    &sensor,
                    &group.settings,
                )
            }
            CaptureData::Scope(shots) => {
                let shot = &shots[p.k];
                let volts: Vec<f64> = shot.waveform.volts.iter().map(|&v| f64::from(v)).collect();
                compare_scope_record(
                    p.label.clone(),
                    p.values.clone(),
                    format!("CH{}", shot.record.channel),
                    &volts,
                    shot.waveform.t0_s,
                    shot.waveform.dt_s,
                    template,
                    &[],
                    &group.sensor,
                    &group.settings,
                )
            }
        }
        .with_context(|| p.label.clone())?;
        outcomes.push((p.x, outcome));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let Some(first_record) = sweep.records.iter().find(|p| !p.apart) else {
        return Err(anyhow!(
            "{}: the sweep selects no records to fit",
            sweep.plan.file.display()
        ));
    };
    let first_group = &sweep.groups[first_record.group];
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
    let provenance = sweep.provenance(
        first_group,
        first,
        format!("{} samples per pixel, seed {}", first.samples, first.seed),
        "per record: see each channel's warnings when the render's noise is not small against the record's".into(),
        render_seconds,
        began,
    );
    let mut report = CompareReport::new(
        format!(
            "{}: {} records against {}, each fitted on its own",
            sweep.plan.file.display(),
            only.len(),
            sweep.plan.template.display()
        ),
        provenance,
    );
    report.headline = head.clone();
    if skipped > 0 {
        report.warnings.push(format!(
            "the {skipped} records the sweep scores apart are not compared here: with --per-record there is no unit fit to score them under"
        ));
    }
    report.warnings.push(
        "each record's gain, floor and offset are fitted on its own here (--per-record); without --per-record a histogram sweep fits the sensor unit (bin width, zone offsets, response) once across its records".into(),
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
        parameter: sweep.parameter.clone(),
        parameter_unit: sweep.parameter_unit(),
        rows,
        global: Vec::new(),
        summary: head,
        held_out: None,
        apart: Vec::new(),
        geometry: None,
    });
    report.records = only.into_iter().map(|o| o.report).collect();
    Ok(report)
}
