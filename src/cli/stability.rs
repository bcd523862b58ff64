//! `tprf stability`: run the numerical stability suite and print its table (or JSON); fails if
//! any case fails.

use anyhow::{Result, bail};
use clap::Args;
use std::io::Write;
use std::time::Instant;

#[derive(Args)]
pub struct StabilityArgs {
    /// Print the results as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: StabilityArgs) -> Result<()> {
    let started = Instant::now();
    let results = tprf::stability::run_suite();
    let wall_s = started.elapsed().as_secs_f64();
    let failed = results.iter().filter(|c| !c.passed).count();
    let mut out = super::stdout::stdout();
    if args.json {
        let json = serde_json::json!({
            "cases": results,
            "passed": results.len() - failed,
            "failed": failed,
            "wall_s": wall_s,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&json)?)?;
    } else {
        write!(out, "{}", tprf::stability::table(&results, 120))?;
        writeln!(out, "wall time {wall_s:.1} s")?;
    }
    out.flush()?;
    if failed > 0 {
        bail!("{failed} of {} stability cases failed", results.len());
    }
    Ok(())
}
