//! The provenance section: which capture and scene (by path and hash), which sensor model,
//! method and effort, the render's own error and what it left out, the noise model, timings,
//! and the tool and format versions, so a reader can recognise the inputs and repeat the run.

use super::format::quantity;
use super::page::escape;
use crate::compare::report::CompareReport;
use std::fmt::Write;

pub fn provenance_section(report: &CompareReport) -> String {
    let p = &report.provenance;
    let rows: [(&str, String, bool); 16] = [
        ("capture", p.capture_path.clone(), false),
        ("capture SHA-256 (manifest)", p.capture_sha256.clone(), true),
        ("capture kind", p.capture_kind.clone(), false),
        ("scene", p.scene_path.clone(), false),
        ("scene SHA-256", p.scene_sha256.clone(), true),
        ("sensor model", p.sensor.clone(), false),
        ("method", p.method.clone(), false),
        ("effort", p.effort.clone(), false),
        ("render error", p.render_error.clone(), false),
        ("left out", p.left_out.clone(), false),
        ("noise model", p.noise_model.clone(), false),
        ("render time", quantity(p.render_seconds, "s", 3), false),
        (
            "comparison time",
            quantity(p.compare_seconds, "s", 3),
            false,
        ),
        ("created (UTC)", p.created_utc.clone(), false),
        (
            "tool version",
            format!("tprf {}", report.tool_version),
            false,
        ),
        (
            "report format",
            format!("{} version {}", report.format, report.format_version),
            false,
        ),
    ];
    let mut out = String::from("<section><h2>Provenance</h2><table>");
    for (label, value, is_hash) in rows {
        let value = if value.is_empty() {
            "—".to_string()
        } else {
            escape(&value)
        };
        let class = if is_hash { " class=\"hash\"" } else { "" };
        let _ = write!(out, "<tr><th>{label}</th><td{class}>{value}</td></tr>");
    }
    out.push_str(
        "</table><p class=\"note\">report.json, written beside this page, holds these figures \
         at full precision and the curves of every record and channel.</p></section>\n",
    );
    out
}
