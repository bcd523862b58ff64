//! The geometry a posed sweep fits once (its `fit_geometry`: the sensor's mounting on the arm,
//! lengths of the scene) in `tprf compare --sweep`: each record's scene at the current
//! geometry, the linearised arrival shift of each zone per parameter (central differences of the
//! zones' mean direct paths, ray-cast), the directions the unit's own timing cannot absorb, and
//! the fitted directions mapped back to the parameters with their covariance.

use super::compare_sweep::{Planned, Sweep};
use anyhow::{Result, anyhow};
use tprf::compare::mounting::{MOUNTING_PARAMETERS, corrected_pose};
use tprf::compare::observability::{
    Direction, MIN_RETAINED, NO_EFFECT_RMS_M, Observability, analyse,
};
use tprf::compare::report::{FittedParameter, GeometryDirection, GeometryReport};
use tprf::compare::sweep::{SweepFit, SweepRecord};
use tprf::compare::zone_paths::{GRID, mean_direct_paths};
use tprf::scene::sweep::GeometryFit;
use tprf::scene::template::regeometry;
use tprf::units::SPEED_OF_LIGHT_M_PER_S;

/// Central-difference step of every geometry parameter, in its units (mm or mrad): large
/// against the ray grid's rounding, small against the curvature of a path in the pose.
const STEP: f64 = 0.5;

/// A parameter a held direction moves by less than this per unit of the direction counts as
/// separable from it.
const SEPARABLE: f64 = 0.01;

/// The longest step along a fitted direction one pass takes (mm or mrad).
const MAX_STEP: f64 = 25.0;

/// One record's zones under the current geometry.
pub(super) struct ZonePaths {
    /// Mean direct path per zone, metres (NaN where a zone sees no light).
    pub paths: Vec<f64>,
    /// Per zone, metres of path per unit of each parameter.
    pub jacobian: Vec<Vec<f64>>,
}

/// The geometry being fitted and where it stands.
pub(super) struct Geometry {
    pub spec: GeometryFit,
    /// Names and units of the parameters, in vector order (mounting first when fitted).
    pub names: Vec<(String, &'static str)>,
    /// Current values (mm, mrad; scene lengths in mm from their template value).
    pub values: Vec<f64>,
    /// The scene lengths' template values, metres.
    starts_m: Vec<f64>,
    /// The analysis of the last pass, and its directions' values and covariance.
    pub last: Option<Observability>,
    /// Steps cut to the trust region so far.
    pub capped: usize,
}

impl Geometry {
    /// The sweep's geometry fit, or None when it asks for none. The scene lengths' starts come
    /// from the first record's scene.
    pub fn of(sweep: &Sweep) -> Result<Option<Geometry>> {
        let Some(spec) = sweep.plan.geometry.clone() else {
            return Ok(None);
        };
        let mut names: Vec<(String, &'static str)> = Vec::new();
        if spec.mounting {
            names.extend(MOUNTING_PARAMETERS.iter().map(|(n, u)| (n.to_string(), *u)));
        }
        let doc: serde_json::Value = serde_json::from_str(&sweep.records[0].scene_text)?;
        let mut starts_m = Vec::new();
        for length in &spec.scene {
            let v = doc
                .pointer(&length.pointer)
                .and_then(|v| v.as_f64())
                .ok_or_else(|| {
                    anyhow!(
                        "{}: fit_geometry: {} names no number in the record's scene",
                        sweep.plan.file.display(),
                        length.pointer
                    )
                })?;
            let start = length.start_m.unwrap_or(v);
            starts_m.push(start);
            names.push((format!("{} (from {start} m)", length.name), "mm"));
        }
        Ok(Some(Geometry {
            values: vec![0.0; names.len()],
            names,
            spec,
            starts_m,
            last: None,
            capped: 0,
        }))
    }

    /// Record `p`'s scene text under geometry `values`.
    pub fn scene_text(&self, sweep: &Sweep, p: &Planned, values: &[f64]) -> Result<String> {
        let group = &sweep.plan.groups[p.group];
        let (pose, rest) = if self.spec.mounting {
            let pose = p
                .pose
                .ok_or_else(|| anyhow!("{}: the record has no pose to correct", p.label))?;
            (Some(corrected_pose(&pose, values)), &values[6..])
        } else {
            (None, values)
        };
        let numbers: Vec<(String, f64)> = self
            .spec
            .scene
            .iter()
            .zip(&self.starts_m)
            .zip(rest)
            .map(|((l, start), mm)| (l.pointer.clone(), start + mm * 1e-3))
            .collect();
        Ok(regeometry(
            &sweep.plan.template,
            &p.scene_text,
            pose.as_ref(),
            &group.scene.lights_at_eye,
            &numbers,
        )?)
    }

    /// Per zone, the mean direct path (metres) at the current values and its derivative per
    /// unit of each parameter.
    pub fn zone_paths(&self, sweep: &Sweep, p: &Planned) -> Result<ZonePaths> {
        let paths = |values: &[f64]| -> Result<Vec<f64>> {
            let text = self.scene_text(sweep, p, values)?;
            let scene = tprf::scene::parse(&sweep.plan.template, &text)?;
            Ok(mean_direct_paths(&scene, GRID))
        };
        let k = self.values.len();
        let mut columns = Vec::with_capacity(k);
        for q in 0..k {
            let mut plus = self.values.clone();
            let mut minus = self.values.clone();
            plus[q] += STEP;
            minus[q] -= STEP;
            let (a, b) = (paths(&plus)?, paths(&minus)?);
            columns.push(
                a.iter()
                    .zip(&b)
                    .map(|(x, y)| {
                        let d = (x - y) / (2.0 * STEP);
                        if d.is_finite() { d } else { 0.0 }
                    })
                    .collect::<Vec<f64>>(),
            );
        }
        let here = paths(&self.values)?;
        Ok(ZonePaths {
            jacobian: (0..here.len())
                .map(|z| columns.iter().map(|c| c[z]).collect())
                .collect(),
            paths: here,
        })
    }

    /// Decide the directions to fit from every fitted record's zone paths, and give each record
    /// its arrival shifts per unit of each direction. `scales` says whether the unit fits a
    /// time scale per zone.
    pub fn linearise(
        &mut self,
        records: &mut [&mut SweepRecord],
        zone_paths: &[ZonePaths],
        fitted: &[bool],
        scales: bool,
    ) -> usize {
        let zones = zone_paths.first().map_or(0, |z| z.paths.len());
        let k = self.values.len();
        let (mut geometry, mut weights) = (vec![Vec::new(); k], Vec::new());
        let mut unit: Vec<Vec<f64>> = vec![Vec::new(); zones + if scales { zones } else { 1 }];
        for ((record, zp), &in_fit) in records.iter().zip(zone_paths).zip(fitted) {
            if !in_fit {
                continue;
            }
            let j = &zp.jacobian;
            for z in 0..zones {
                let counts = &record.channels[z].measured;
                let low = counts.iter().copied().fold(f64::INFINITY, f64::min);
                let seen = zp.paths[z].is_finite();
                let signal = counts.iter().map(|c| c - low).sum::<f64>().max(0.0);
                weights.push(if seen { signal } else { 0.0 });
                for (q, column) in geometry.iter_mut().enumerate() {
                    column.push(j[z][q]);
                }
                // The unit's columns: each zone's offset, and the record's arrival scaled by
                // each zone's time scale (or by the bin width alone).
                let arrival = if zp.paths[z].is_finite() {
                    zp.paths[z]
                } else {
                    0.0
                };
                for (l, column) in unit.iter_mut().enumerate() {
                    let value = if l < zones {
                        f64::from(u8::from(l == z))
                    } else if scales {
                        arrival * f64::from(u8::from(l - zones == z))
                    } else {
                        arrival
                    };
                    column.push(value);
                }
            }
        }
        let analysis = analyse(&geometry, &unit, &weights);
        for (record, zp) in records.iter_mut().zip(zone_paths) {
            record.geometry = zp
                .jacobian
                .iter()
                .map(|per_parameter| {
                    analysis
                        .fitted
                        .iter()
                        .map(|d| {
                            per_parameter
                                .iter()
                                .zip(&d.vector)
                                .map(|(a, b)| a * b)
                                .sum::<f64>()
                                / SPEED_OF_LIGHT_M_PER_S
                        })
                        .collect()
                })
                .collect();
        }
        let fitted_count = analysis.fitted.len();
        self.last = Some(analysis);
        fitted_count
    }

    /// Move the values by the fit's steps along the fitted directions; the size of the step
    /// relative to its standard error (the largest over the directions).
    pub fn step(&mut self, fit: &SweepFit) -> f64 {
        let Some(analysis) = &self.last else {
            return 0.0;
        };
        let n = fit.globals.geometry.len();
        let se = fit.scaled_std_errors();
        let first = se.len() - n;
        let mut worst = 0.0f64;
        for (i, (d, a)) in analysis
            .fitted
            .iter()
            .zip(&fit.globals.geometry)
            .enumerate()
        {
            // The shifts are linear in the geometry only near the render: a longer step is
            // cut to the trust region and the next pass goes on from there.
            let a = &a.clamp(-MAX_STEP, MAX_STEP);
            if a.abs() == MAX_STEP {
                self.capped += 1;
            }
            for (v, x) in self.values.iter_mut().zip(&d.vector) {
                *v += a * x;
            }
            worst = worst.max((a / se[first + i]).abs());
        }
        worst
    }

    /// Whether parameter q is estimated on its own: no direction held at the start moves it by
    /// more than [`SEPARABLE`] per unit (otherwise its value depends on where the held
    /// combination was left, which the sweep cannot say).
    pub fn separable(&self, q: usize) -> bool {
        self.last
            .as_ref()
            .is_none_or(|a| a.held.iter().all(|h| h.vector[q].abs() < SEPARABLE))
    }

    /// The parameters as report rows: values with the standard errors the fitted directions
    /// give them (what is held contributes none: it is not estimated).
    pub fn report_rows(&self, fit: &SweepFit) -> Vec<FittedParameter> {
        let k = self.values.len();
        let n = fit.globals.geometry.len();
        let total = fit.covariance.len();
        let scale = (fit.deviance / fit.dof.max(1) as f64).max(1.0);
        let directions: Vec<&Direction> = self
            .last
            .as_ref()
            .map(|a| a.fitted.iter().collect())
            .unwrap_or_default();
        (0..k)
            .map(|q| {
                let mut variance = 0.0;
                for (i, di) in directions.iter().enumerate() {
                    for (j, dj) in directions.iter().enumerate() {
                        let c = fit.covariance[total - n + i][total - n + j];
                        variance += di.vector[q] * c * dj.vector[q];
                    }
                }
                let se = (variance * scale).max(0.0).sqrt();
                let value = self.values[q];
                let name = if self.separable(q) {
                    self.names[q].0.clone()
                } else {
                    format!(
                        "{} (not separable: a held combination moves it; value and error with that combination at its start)",
                        self.names[q].0
                    )
                };
                FittedParameter {
                    name,
                    value,
                    std_error: se,
                    ci95: [value - 1.96 * se, value + 1.96 * se],
                    unit: self.names[q].1.into(),
                }
            })
            .collect()
    }

    /// The directions of the last pass for report.json, fitted ones with their steps.
    pub fn report(&self, fit: &SweepFit) -> Option<GeometryReport> {
        let analysis = self.last.as_ref()?;
        let n = fit.globals.geometry.len();
        let se = fit.scaled_std_errors();
        let first = se.len() - n;
        let direction = |d: &Direction, step: Option<(f64, f64)>| GeometryDirection {
            vector: d.vector.clone(),
            retained: d.retained,
            rms_effect_path_mm: d.rms_effect_m * 1e3,
            step: step.map(|s| s.0),
            std_error: step.map(|s| s.1),
        };
        Some(GeometryReport {
            parameters: self.names.iter().map(|(n, _)| n.clone()).collect(),
            fitted: analysis
                .fitted
                .iter()
                .enumerate()
                .map(|(i, d)| direction(d, Some((fit.globals.geometry[i], se[first + i]))))
                .collect(),
            held: analysis.held.iter().map(|d| direction(d, None)).collect(),
        })
    }

    /// What the report says of the directions held at their start.
    pub fn notes(&self) -> Vec<String> {
        let Some(analysis) = &self.last else {
            return Vec::new();
        };
        let combination = |d: &Direction| -> String {
            let mut terms: Vec<(f64, &str)> = d
                .vector
                .iter()
                .zip(&self.names)
                .filter(|(x, _)| x.abs() >= 0.05)
                .map(|(x, (n, _))| (*x, n.as_str()))
                .collect();
            terms.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
            terms
                .iter()
                .map(|(x, n)| format!("{x:+.2} {n}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let mut notes = vec![format!(
            "geometry: {} of {} directions fitted (each keeps at least 1% of its effect once the unit's offsets and scales have absorbed what they can), {} held at the start",
            analysis.fitted.len(),
            self.values.len(),
            analysis.held.len()
        )];
        for d in &analysis.fitted {
            notes.push(format!(
                "geometry fitted: {} ({:.1}% of its effect is the unit's to absorb; {:.3} mm of path per unit)",
                combination(d),
                100.0 * (1.0 - d.retained),
                d.rms_effect_m * 1e3
            ));
        }
        for d in &analysis.held {
            let own_um = d.rms_effect_m * d.retained.sqrt() * 1e6;
            let why = if d.retained == 0.0 && d.rms_effect_m < NO_EFFECT_RMS_M {
                "moves no return".to_string()
            } else if d.retained >= MIN_RETAINED {
                format!(
                    "{:.2}% of its effect is its own, but that part moves returns by only {own_um:.2} um of path per unit",
                    100.0 * d.retained
                )
            } else {
                format!(
                    "{:.2}% of its effect is left once the unit's offsets and scales absorb theirs",
                    100.0 * d.retained
                )
            };
            notes.push(format!(
                "geometry held at the start, the sweep cannot fit it: {} ({why})",
                combination(d)
            ));
        }
        notes
    }
}
