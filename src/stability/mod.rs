//! The numerical stability suite (issue 3, part 5): scenes at the edges of what the renderers must
//! handle, each rendered from JSON text in memory and checked against an invariant that can fail.
//!
//! Every case also checks that no layer holds a NaN, an infinity or a negative bin. Tolerances
//! are statistical for the path tracer (z scores from its own variance estimates) and stated
//! discretisation or rounding limits for the deterministic cells method. Like the physics core,
//! the suite does no I/O: `tprf stability` and `tests/stability.rs` print what it returns.

mod boxes;
mod linearity;
mod scale;
mod surfaces;

use crate::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};
use crate::scene::Scene;
use crate::tprf::Tprf;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

/// The outcome of one stability case.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CaseResult {
    /// Short identifier, e.g. `white-box-0.99`.
    pub name: String,
    /// The invariant the case checks, in one sentence.
    pub invariant: String,
    pub passed: bool,
    /// The measured figures the verdict rests on; for a failure, what failed first.
    pub figure: String,
}

/// The results as a text table: one row per case with its verdict, the invariant and the figure
/// under it, wrapped to `width` columns.
pub fn table(results: &[CaseResult], width: usize) -> String {
    let name_width = name_column_width(results.iter().map(|c| c.name.as_str()));
    let mut out = table_header(name_width);
    for c in results {
        out.push_str(&table_row(c, name_width, width));
    }
    out.push_str(&table_footer(results));
    out
}

/// The width of the table's name column for cases of these names.
pub fn name_column_width<'a>(names: impl Iterator<Item = &'a str>) -> usize {
    names.map(str::len).max().unwrap_or(4).max(4)
}

/// The table's first line.
pub fn table_header(name_width: usize) -> String {
    format!(
        "{:<name_width$}  {:<6}  INVARIANT / FIGURE\n",
        "CASE", "RESULT"
    )
}

/// One case's lines of the table, so a caller can print each case as it ends.
pub fn table_row(c: &CaseResult, name_width: usize, width: usize) -> String {
    let indent = name_width + 2 + 6 + 2;
    let text_width = width.saturating_sub(indent).max(30);
    let verdict = if c.passed { "PASS" } else { "FAIL" };
    let mut lines = wrap(&c.invariant, text_width);
    lines.extend(wrap(&format!("-> {}", c.figure), text_width));
    let mut out = String::new();
    for (i, line) in lines.iter().enumerate() {
        if i == 0 {
            out.push_str(&format!("{:<name_width$}  {verdict:<6}  {line}\n", c.name));
        } else {
            out.push_str(&format!("{:indent$}{line}\n", ""));
        }
    }
    out
}

/// The table's last line: how many cases passed.
pub fn table_footer(results: &[CaseResult]) -> String {
    let failed = results.iter().filter(|c| !c.passed).count();
    format!(
        "{} of {} cases passed{}\n",
        results.len() - failed,
        results.len(),
        if failed > 0 {
            format!(", {failed} failed")
        } else {
            String::new()
        }
    )
}

/// Greedy word wrap; a word longer than `width` gets a line of its own.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.len() + 1 + word.len() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

/// One case: its name, the invariant it checks, and the function that renders and checks.
struct Case {
    name: &'static str,
    invariant: &'static str,
    run: fn(&mut Report) -> Result<(), String>,
}

/// Every case, in the order the table lists them.
fn cases() -> Vec<Case> {
    let mut all = Vec::new();
    all.extend(boxes::cases());
    all.extend(scale::cases());
    all.extend(surfaces::cases());
    all.extend(linearity::cases());
    all
}

/// Run every case of the suite (about 10 s in release on two cores).
///
/// A case that panics or whose scene does not parse is reported as failed, with the message as
/// its figure; the other cases still run. (An allocation failure aborts the process: no case
/// here is allowed to need more than a few hundred MiB.)
pub fn run_suite() -> Vec<CaseResult> {
    run_cases(&|_| true)
}

/// Run the cases whose name `select` accepts, in suite order.
pub fn run_cases(select: &dyn Fn(&str) -> bool) -> Vec<CaseResult> {
    run_cases_each(select, &mut |_| {})
}

/// Run the cases whose name `select` accepts, in suite order, handing each result to `done` as
/// soon as its case ends (for a caller that prints progress).
pub fn run_cases_each(
    select: &dyn Fn(&str) -> bool,
    done: &mut dyn FnMut(&CaseResult),
) -> Vec<CaseResult> {
    cases()
        .into_iter()
        .filter(|c| select(c.name))
        .map(|case| {
            let result = run_case(case);
            done(&result);
            result
        })
        .collect()
}

/// The names of every case, in suite order.
pub fn case_names() -> Vec<&'static str> {
    cases().iter().map(|c| c.name).collect()
}

fn run_case(case: Case) -> CaseResult {
    let mut report = Report::default();
    let outcome = catch_unwind(AssertUnwindSafe(|| (case.run)(&mut report)));
    let aborted = match outcome {
        Ok(Ok(())) => None,
        Ok(Err(message)) => Some(message),
        Err(panic) => Some(format!(
            "panicked: {}",
            panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("(no message)")
        )),
    };
    if let Some(message) = aborted {
        report.failures.insert(0, message);
    }
    let passed = report.failures.is_empty();
    let figure = if passed {
        report.figures.join("; ")
    } else {
        let mut parts = vec![format!("FAILED: {}", report.failures.join("; "))];
        parts.extend(report.figures.iter().cloned());
        parts.join("; ")
    };
    CaseResult {
        name: case.name.to_string(),
        invariant: case.invariant.to_string(),
        passed,
        figure,
    }
}

/// What a case measured and which of its checks failed.
#[derive(Default)]
struct Report {
    figures: Vec<String>,
    failures: Vec<String>,
}

impl Report {
    fn figure(&mut self, text: impl Into<String>) {
        self.figures.push(text.into());
    }

    /// Record a failure described by `failure` unless `ok`; returns `ok`.
    fn check(&mut self, ok: bool, failure: impl FnOnce() -> String) -> bool {
        if !ok {
            self.failures.push(failure());
        }
        ok
    }

    /// No NaN, infinity or negative value in any layer, the total or the variances.
    fn sane(&mut self, what: &str, t: &Tprf) -> bool {
        let problem = insane(t);
        self.check(problem.is_none(), || {
            format!("{what}: {}", problem.unwrap_or_default())
        })
    }
}

/// The first bin of `t` that is NaN, infinite or negative, described; `None` if all are sane.
fn insane(t: &Tprf) -> Option<String> {
    let bad = |v: f64| !(v.is_finite() && v >= 0.0);
    for (k, layer) in t.layers.iter().enumerate() {
        if let Some(i) = layer.iter().position(|&v| bad(v)) {
            return Some(format!("layer {k} bin {i} is {:e}", layer[i]));
        }
    }
    for (k, layer) in t.layer_error.iter().enumerate() {
        if let Some(i) = layer.iter().position(|&v| bad(f64::from(v))) {
            return Some(format!(
                "standard error of layer {k} bin {i} is {:e}",
                layer[i]
            ));
        }
    }
    if let Some(i) = t.total_error.iter().position(|&v| bad(f64::from(v))) {
        return Some(format!(
            "total standard error [{i}] is {:e}",
            t.total_error[i]
        ));
    }
    for (name, values) in [
        ("total", &t.total),
        ("pixel sum variance", &t.pixel_sum_variance),
    ] {
        if let Some(i) = values.iter().position(|&v| bad(v)) {
            return Some(format!("{name} [{i}] is {:e}", values[i]));
        }
    }
    None
}

/// Parse scene text held in memory; errors name `stability-<case>.json`.
fn scene(case: &str, text: &str) -> Result<Scene, String> {
    let name = format!("stability-{case}.json");
    crate::scene::parse(Path::new(&name), text).map_err(|e| e.to_string())
}

/// Render with the path tracer.
fn path(scene: &Scene, samples: u64, seed: u64, max_bounces: usize) -> Result<Tprf, String> {
    let settings = RenderSettings {
        samples,
        seed,
        max_bounces,
        max_depth: DEFAULT_MAX_DEPTH,
        ..Default::default()
    };
    render(scene, Method::Path, &settings, &|_| {})
        .map(|(t, _)| t)
        .map_err(|e| format!("path render: {e}"))
}

/// Render with the deterministic cells method.
fn cells(
    scene: &Scene,
    cell_size_m: f64,
    eye_grid: usize,
    tolerance: f64,
    max_bounces: usize,
) -> Result<Tprf, String> {
    let settings = RenderSettings {
        cell_size_m,
        eye_grid,
        tolerance,
        max_bounces,
        ..Default::default()
    };
    render(scene, Method::Cells, &settings, &|_| {})
        .map(|(t, _)| t)
        .map_err(|e| format!("cells render: {e}"))
}

/// Sum of one layer's bin variances: the variance of the layer's sum when each sample adds to at
/// most one bin of the layer, and an upper bound on it when a sample's bins are negatively
/// correlated (as they are for a layer's single arrival per path).
fn layer_sum_variance(t: &Tprf, layer: usize) -> f64 {
    t.layer_variance_sum(layer)
}

/// z score of `estimate` against `truth` with variance `variance`; infinite when the variance is
/// zero and they differ (no sample saw what the truth says is there).
fn z_score(estimate: f64, truth: f64, variance: f64) -> f64 {
    if variance > 0.0 {
        (estimate - truth) / variance.sqrt()
    } else if estimate == truth {
        0.0
    } else {
        f64::INFINITY
    }
}

/// A number as JSON text that parses back to the same f64.
fn num(x: f64) -> String {
    format!("{x:e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_through_their_json_text() {
        for x in [
            1e-15,
            707.1067811865476,
            6.671281903963041e-6,
            1.0,
            0.1 + 0.2,
        ] {
            let back: f64 = serde_json::from_str(&num(x)).unwrap();
            assert_eq!(back, x);
        }
    }

    #[test]
    fn the_sanity_check_catches_nan_infinity_and_negative_bins() {
        use crate::tprf::{PixelLayout, Quantity, TimeAxis};
        let layout = PixelLayout {
            width: 1,
            height: 1,
            kind: "pixel",
        };
        let fresh = || {
            Tprf::zeros(
                TimeAxis::from_path_m(0.0, 1.0, 4),
                layout,
                Quantity::Fluence,
                2,
            )
        };
        assert_eq!(insane(&fresh()), None);
        for bad in [f64::NAN, f64::INFINITY, -1e-300] {
            // -1e-300 would round to -0.0 in f32, which is not negative.
            let bad_f32 = if bad < 0.0 { -1e-30 } else { bad as f32 };
            let mut t = fresh();
            t.layers[3][2] = bad;
            assert!(insane(&t).unwrap().contains("layer 3 bin 2"));
            let mut t = fresh();
            t.total_error[1] = bad_f32;
            assert!(insane(&t).unwrap().contains("total standard error [1]"));
            let mut t = fresh();
            t.layer_error[2][3] = bad_f32;
            assert!(insane(&t).unwrap().contains("layer 2 bin 3"));
        }
    }

    #[test]
    fn the_table_wraps_and_counts() {
        let results = vec![
            CaseResult {
                name: "a".into(),
                invariant: "one two three four five six seven eight nine ten".into(),
                passed: true,
                figure: "x = 1".into(),
            },
            CaseResult {
                name: "bee".into(),
                invariant: "short".into(),
                passed: false,
                figure: "FAILED: y".into(),
            },
        ];
        let text = table(&results, 50);
        assert!(text.lines().all(|l| l.len() <= 50), "{text}");
        assert!(text.contains("bee   FAIL    short"), "{text}");
        assert!(text.ends_with("1 of 2 cases passed, 1 failed\n"), "{text}");
    }

    #[test]
    fn a_failing_check_fails_its_case() {
        let result = run_case(Case {
            name: "demo",
            invariant: "demo",
            run: |r| {
                r.figure("x = 1");
                r.check(1.0 > 2.0, || "1 is not above 2".to_string());
                Ok(())
            },
        });
        assert!(!result.passed);
        assert!(
            result.figure.starts_with("FAILED: 1 is not above 2"),
            "{}",
            result.figure
        );
        let result = run_case(Case {
            name: "demo",
            invariant: "demo",
            run: |_| panic!("boom"),
        });
        assert!(!result.passed && result.figure.contains("boom"));
    }
}
