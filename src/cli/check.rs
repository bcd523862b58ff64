//! `tprf check SCENE`: validate a scene and say what a render will compute and leave out.

use super::render::MethodArg;
use super::shared_args::{CellsArgs, MemoryArgs};
use super::summary::describe_scene;
use anyhow::Result;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use tprf::render::{CellsPlan, RenderSettings, cells_plan};

#[derive(Args)]
pub struct CheckArgs {
    /// Scene file (JSON).
    scene: PathBuf,
    /// Bounce layers to plan for (default: the scene's, else 8).
    #[arg(long)]
    max_bounces: Option<usize>,
    #[command(flatten)]
    memory: MemoryArgs,
    /// Also plan this method's own work: for `cells`, its patches (culled, graded toward contact
    /// lines), samples and which gathers fit in memory.
    #[arg(long, value_enum, default_value = "path")]
    method: MethodArg,
    #[command(flatten)]
    cells: CellsArgs,
    /// Print the plan as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: CheckArgs) -> Result<()> {
    let memory_limit = args.memory.bytes();
    let scene = tprf::scene::load_with_limit(&args.scene, memory_limit)?;
    let max_bounces = args.max_bounces.unwrap_or(scene.defaults.max_bounces);
    tprf::scene::check_memory(&scene, &args.scene, max_bounces, memory_limit)?;
    let cells = matches!(args.method, MethodArg::Cells);
    let mut plan = describe_scene(
        &scene,
        &args.scene,
        max_bounces,
        scene.defaults.samples,
        cells,
    );
    if cells {
        let settings = RenderSettings {
            max_bounces,
            cell_size_m: args.cells.cell_size,
            eye_grid: args.cells.eye_grid,
            memory_limit_bytes: memory_limit,
            ..RenderSettings::default()
        };
        let cells = cells_plan(&scene, &settings)
            .map_err(|e| anyhow::anyhow!("{}: --method cells: {e}", args.scene.display()))?;
        plan.text.push_str(&describe_cells(&cells, &settings));
        plan.text.push_str(&describe_cost(&cells.cost));
        plan.json["cells"] = cells_json(&cells);
        plan.json["cells"]["cost"] = cost_json(&cells.cost);
    }
    let mut out = super::stdout::stdout();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&plan.json)?)?;
    } else {
        write!(out, "{}", plan.text)?;
    }
    Ok(())
}

/// The cells plan as lines of the check's summary.
fn describe_cells(p: &CellsPlan, settings: &RenderSettings) -> String {
    let mut text = format!(
        "cells      {} patch sides of at most {} m; {} patches culled (no light path through them can arrive in the window)\n",
        p.sides, settings.cell_size_m, p.culled_patches
    );
    for g in &p.graded {
        text.push_str(&format!(
            "graded     primitive {}: {} contact line(s), {} patches where a uniform grid has {}, narrowest strip {:.4} m\n",
            g.primitive, g.contact_lines, g.patches, g.uniform_patches, g.finest_m
        ));
    }
    text.push_str(&format!(
        "samples    bounces 0-1 on up to {0} x {0} directions per pixel (refined until --tol is met); eye {1} ({2} plain, split near other surfaces); gather {3} ({4} plain)\n",
        p.direct_grid, p.eye_samples, p.eye_samples_plain, p.gather_samples, p.gather_samples_plain
    ));
    let gather = if !p.gather_kept {
        "left out: its kernels would not fit in an eighth of the memory limit, so bounces 3 and up read the radiosity of the patch each eye sample lands on (a coarser time profile); raise --memory-limit-mib or --cell-size"
    } else if p.point_light_bounce2 && !p.quarter_gather_kept {
        "kept from the patches; bounces 3 and 4 from the patches' quarters left out (their kernels would not fit in an eighth of the memory limit)"
    } else if p.point_light_bounce2 {
        "kept, bounces 3 and 4 from the patches' quarters"
    } else {
        "kept from the patches (an area light: bounce 2 and the quarters come from the patch solution)"
    };
    text.push_str(&format!("gather     {gather}\n"));
    text
}

fn cells_json(p: &CellsPlan) -> serde_json::Value {
    serde_json::json!({
        "sides": p.sides,
        "culled_patches": p.culled_patches,
        "graded": p.graded.iter().map(|g| serde_json::json!({
            "primitive": g.primitive, "contact_lines": g.contact_lines, "patches": g.patches,
            "uniform_patches": g.uniform_patches, "finest_m": g.finest_m,
        })).collect::<Vec<_>>(),
        "direct_grid": p.direct_grid,
        "eye_samples": p.eye_samples,
        "eye_samples_plain": p.eye_samples_plain,
        "gather_samples": p.gather_samples,
        "gather_samples_plain": p.gather_samples_plain,
        "gather_kept": p.gather_kept,
        "quarter_gather_kept": p.quarter_gather_kept,
        "point_light_bounce2": p.point_light_bounce2,
    })
}

/// The cells render's cost estimate as a line of the check's summary, with its basis.
fn describe_cost(c: &tprf::render::CellsCost) -> String {
    let receivers = if c.bounce2_receivers > 0 {
        format!(
            " ({} receivers gathered from the point lights)",
            c.bounce2_receivers
        )
    } else {
        String::new()
    };
    format!(
        "cost       about {} on {} worker(s): an estimate from the counts below and rates measured on a 2-core machine (within about 3x there, except where the light leaves the window long before the transfer's contraction stops the series, as in the white box: fewer bounces run; scale by your machine)\n\
         \x20          {} up to bounce 1 ({:.2e} shadow rays, {:.2e} patch links, {:.2e} gather kernels); {} for bounce 2{receivers}; \
         then {} per bounce ({:.2e} links x {} time bins, and the gathers) for about {} bounces in all \
         (the transfer contracts by about {:.3} per bounce on a 4x coarser tessellation); a render's progress says how many are left as it runs\n",
        seconds_text(c.total_s),
        c.workers,
        seconds_text(c.before_series_s),
        c.shadow_rays as f64,
        c.link_pairs as f64,
        c.gather_kernels as f64,
        seconds_text(c.bounce2_s),
        seconds_text(c.per_bounce_s),
        c.link_pairs as f64,
        c.time_bins,
        c.bounces_estimate,
        c.contraction_estimate,
    )
}

/// Seconds as `0.42 s`, `12 s`, `3.5 min` or `2.1 h`.
fn seconds_text(seconds: f64) -> String {
    if seconds >= 2.0 * 3600.0 {
        format!("{:.1} h", seconds / 3600.0)
    } else if seconds >= 120.0 {
        format!("{:.1} min", seconds / 60.0)
    } else if seconds >= 10.0 {
        format!("{seconds:.0} s")
    } else {
        format!("{seconds:.2} s")
    }
}

fn cost_json(c: &tprf::render::CellsCost) -> serde_json::Value {
    serde_json::json!({
        "estimate": true,
        "total_seconds": c.total_s,
        "workers": c.workers,
        "before_series_seconds": c.before_series_s,
        "bounce2_seconds": c.bounce2_s,
        "per_bounce_seconds": c.per_bounce_s,
        "bounces_estimate": c.bounces_estimate,
        "contraction_estimate": c.contraction_estimate,
        "shadow_rays": c.shadow_rays,
        "link_pairs": c.link_pairs,
        "gather_kernels": c.gather_kernels,
        "bounce2_receivers": c.bounce2_receivers,
        "time_bins": c.time_bins,
    })
}
