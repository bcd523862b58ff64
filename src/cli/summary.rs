//! Text and JSON descriptions of a scene plan (for `check`) and of a finished render.

use serde_json::{Value, json};
use std::fmt::Write;
use std::path::Path;
use tprf::render::RenderStats;
use tprf::scene::{Light, Material, Region, Scene};
use tprf::tprf::Tprf;
use tprf::units::format_bytes;

pub struct Described {
    pub text: String,
    pub json: Value,
}

/// What a render of `scene` will compute and what it will leave out; the notes about the cells
/// method only when `cells` (a cells render, or a check of one).
pub fn describe_scene(
    scene: &Scene,
    file: &Path,
    max_bounces: usize,
    samples: u64,
    cells: bool,
) -> Described {
    let eye = &scene.eye;
    let axis = eye.axis;
    let pixels = eye.layout.count();
    let memory = Tprf::bytes_needed(axis.count as u128, pixels as u128, max_bounces) as u64;
    let count = |f: fn(&Material) -> bool| {
        scene
            .primitives
            .iter()
            .filter(|p| f(&scene.materials[p.material as usize]))
            .count()
    };
    let virtual_count = count(|m| matches!(m, Material::Virtual));
    let mirrors = count(|m| matches!(m, Material::Mirror { .. }));
    let delta_lights = scene
        .lights
        .iter()
        .filter(|l| !matches!(l, Light::Area { .. }))
        .count();
    let fov = match eye.regions.first() {
        Some(Region::Cone { half_angle_rad }) if pixels == 1 => {
            format!("cone of half-angle {:.4} deg", half_angle_rad.to_degrees())
        }
        _ => format!(
            "{} x {} {}s",
            eye.layout.width, eye.layout.height, eye.layout.kind
        ),
    };
    // The path tracer's notes for a path render, the cells method's for a cells one.
    let mut notes = Vec::new();
    if !cells {
        notes.push(format!(
            "paths longer than {:.6} m of optical path are stopped: they cannot arrive before the window ends",
            axis.end_m()
        ));
    }
    if !cells && virtual_count > 0 {
        notes.push(format!("{virtual_count} virtual interfaces are transparent to the path tracer (they matter to region-based solvers only)"));
    }
    if !cells && mirrors > 0 && delta_lights > 0 {
        notes.push("light from a point light or laser reflected by a mirror straight into a Lambertian path (a caustic) cannot be found by tracing from the eye; the path method leaves it out".to_string());
    }
    match tprf::render::cells_supported(scene) {
        _ if !cells => {}
        Ok(()) => notes.push(
            "--method cells: iterates bounces until its bound on the remaining bounces of the discretised (tessellated) transfer is below --tol of the window's total (gather and tessellation error not bounded), or until no radiosity left can reach the eye before the window ends, or past --max-bounces K when it is given (its bound then covers the rest); only bounce 1 when no light scattered twice can arrive in the window; transfers skip bins whose light would arrive after it"
                .to_string(),
        ),
        Err(e) => notes.push(format!("--method cells is not available for this scene: {e}")),
    }
    if cells && !scene.regions.is_empty() {
        notes.push(format!(
            "{} convex regions declared: the cells method decides visibility by walking through their portals",
            scene.regions.len()
        ));
    }
    notes.extend(scene.warnings.iter().cloned());

    let mut text = String::new();
    let _ = writeln!(text, "scene      {}", file.display());
    if !scene.description.is_empty() {
        let _ = writeln!(text, "           {}", scene.description);
    }
    let _ = writeln!(text, "sha256     {}", scene.sha256);
    let _ = writeln!(
        text,
        "geometry   {} primitives, {} materials, {} lights ({:.6e} J emitted in all)",
        scene.primitives.len(),
        scene.materials.len(),
        scene.lights.len(),
        scene.total_emitted_j()
    );
    let _ = writeln!(
        text,
        "eye        {fov}, response {}, values in {}",
        eye.response.quantity().name(),
        eye.response.quantity().unit()
    );
    let _ = writeln!(
        text,
        "bins       {} of {:.6e} s ({:.6} m of optical path)",
        axis.count,
        axis.width_s(),
        axis.width_m
    );
    let _ = writeln!(
        text,
        "window     {:.6e} s to {:.6e} s ({:.6} m to {:.6} m)",
        axis.start_s(),
        axis.end_s(),
        axis.start_m,
        axis.end_m()
    );
    let _ = writeln!(
        text,
        "layers     bounce 0..{max_bounces} separately, then one layer for more than {max_bounces}"
    );
    let _ = writeln!(
        text,
        "samples    {samples} per pixel x {pixels} pixels = {} paths",
        samples as u128 * pixels as u128
    );
    let _ = writeln!(text, "memory     {} for the result", format_bytes(memory));
    for n in &notes {
        let _ = writeln!(text, "note       {n}");
    }
    let json = json!({
        "scene": file.display().to_string(),
        "description": scene.description,
        "sha256": scene.sha256,
        "primitives": scene.primitives.len(),
        "materials": scene.materials.len(),
        "lights": scene.lights.len(),
        "emitted_j": scene.total_emitted_j(),
        "eye": { "field_of_view": fov, "pixels": pixels, "width": eye.layout.width, "height": eye.layout.height,
                 "response": eye.response.quantity().name(), "unit": eye.response.quantity().unit() },
        "bins": { "count": axis.count, "width_s": axis.width_s(), "width_m": axis.width_m,
                  "start_s": axis.start_s(), "end_s": axis.end_s(), "start_m": axis.start_m, "end_m": axis.end_m() },
        "max_bounces": max_bounces,
        "samples_per_pixel": samples,
        "memory_bytes": memory,
        "notes": notes,
    });
    Described { text, json }
}

/// Per-layer shares, peak and what was left out of a finished render.
pub fn describe_result(tprf: &Tprf, wall_seconds: f64, stats: &RenderStats) -> Described {
    let paths = stats.paths;
    let total = tprf.total_sum();
    let mut text = String::new();
    let _ = writeln!(
        text,
        "total      {:.6e} {} summed over bins and pixels",
        total,
        tprf.quantity.unit()
    );
    let names = tprf::output::layer_names(tprf.max_bounce);
    let mut shares = serde_json::Map::new();
    let mut line = String::from("bounces   ");
    for (k, name) in names.iter().enumerate() {
        let s = tprf.layer_sum(k);
        shares.insert(name.clone(), json!(s));
        if s != 0.0 {
            let _ = write!(
                line,
                " {}={:.3}%",
                name.trim_start_matches("bounce_"),
                100.0 * s / total
            );
        }
    }
    let _ = writeln!(text, "{line}");
    if tprf.pixels.count() == 1 {
        if let Some(t) = tprf.peak_time_s(0) {
            let _ = writeln!(
                text,
                "peak       {:.6e} s ({:.6} m of optical path)",
                t,
                tprf::units::path_m_from_s(t)
            );
        }
    }
    let left = &tprf.left_out;
    let _ = writeln!(
        text,
        "left out   {} paths cut past the window end; {} at the depth cap",
        left.paths_cut_past_window, left.paths_at_depth_cap
    );
    let _ = writeln!(text, "           {}", left.note);
    if paths > 0 {
        let rate = paths as f64 / wall_seconds.max(1e-9);
        let _ = writeln!(
            text,
            "time       {wall_seconds:.3} s wall, {rate:.3e} paths/s"
        );
    } else {
        let _ = writeln!(text, "time       {wall_seconds:.3} s wall");
    }
    if let Some(sampling) = tprf.sampling {
        let _ = writeln!(
            text,
            "sampling   {} sampler, {} samples per batch, {} batches per pixel (the variance is their spread)",
            sampling.sampler,
            sampling.batch,
            tprf.samples_per_pixel / sampling.batch.max(1)
        );
    }
    let phases: Vec<String> = stats
        .phases
        .iter()
        .map(|(name, seconds)| format!("{name} {seconds:.3} s"))
        .collect();
    if !phases.is_empty() {
        let _ = writeln!(text, "phases     {}", phases.join(", "));
    }
    let phase_seconds: serde_json::Map<String, serde_json::Value> = stats
        .phases
        .iter()
        .map(|(name, seconds)| (name.to_string(), json!(seconds)))
        .collect();
    let json = json!({
        "total": total,
        "unit": tprf.quantity.unit(),
        "layer_sums": shares,
        "peak_time_s": if tprf.pixels.count() == 1 { tprf.peak_time_s(0) } else { None },
        "left_out": { "paths_cut_past_window": left.paths_cut_past_window, "paths_at_depth_cap": left.paths_at_depth_cap,
                      "energy_bound": left.energy_bound, "note": left.note },
        "wall_seconds": wall_seconds,
        "phase_seconds": phase_seconds,
        "paths": paths,
    });
    Described { text, json }
}
