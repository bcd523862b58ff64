//! `tprf check SCENE`: validate a scene and say what a render will compute and leave out.

use super::summary::describe_scene;
use anyhow::Result;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args)]
pub struct CheckArgs {
    /// Scene file (JSON).
    scene: PathBuf,
    /// Bounce layers to plan for (default: the scene's, else 8).
    #[arg(long)]
    max_bounces: Option<usize>,
    /// Refuse scenes whose result needs more memory than this, MiB.
    #[arg(long, default_value_t = tprf::scene::DEFAULT_MEMORY_LIMIT_BYTES >> 20)]
    memory_limit_mib: u64,
    /// Print the plan as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: CheckArgs) -> Result<()> {
    let memory_limit = args.memory_limit_mib.saturating_mul(1 << 20);
    let scene = tprf::scene::load_with_limit(&args.scene, memory_limit)?;
    let max_bounces = args.max_bounces.unwrap_or(scene.defaults.max_bounces);
    tprf::scene::check_memory(&scene, &args.scene, max_bounces, memory_limit)?;
    let plan = describe_scene(&scene, &args.scene, max_bounces, scene.defaults.samples);
    let mut out = super::stdout::stdout();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&plan.json)?)?;
    } else {
        write!(out, "{}", plan.text)?;
    }
    Ok(())
}
