//! `tprf stability`: run the numerical stability suite and print its table (or JSON); fails if
//! any case fails. The table is printed row by row as each case ends.

use super::exit::{FailAs, Failure};
use anyhow::{Result, anyhow};
use clap::Args;
use std::io::Write;
use std::time::Instant;
use tprf::stability::{
    case_names, name_column_width, run_cases_each, table_footer, table_header, table_row,
};

#[derive(Args)]
pub struct StabilityArgs {
    /// Print the results as JSON (at the end; without it each case's row is printed as it ends).
    #[arg(long)]
    json: bool,
}

/// Columns the text table is wrapped to.
const TABLE_WIDTH: usize = 120;

pub fn run(args: StabilityArgs) -> Result<()> {
    let started = Instant::now();
    let mut out = super::stdout::stdout();
    let name_width = name_column_width(case_names().into_iter());
    // A write error is kept and returned after the suite, since the callback cannot return one.
    let mut printed: std::io::Result<()> = Ok(());
    if !args.json {
        printed = out
            .write_all(table_header(name_width).as_bytes())
            .and_then(|()| out.flush());
    }
    let results = run_cases_each(&|_| true, &mut |case| {
        if !args.json && printed.is_ok() {
            printed = out
                .write_all(table_row(case, name_width, TABLE_WIDTH).as_bytes())
                .and_then(|()| out.flush());
        }
    });
    printed?;
    let wall_s = started.elapsed().as_secs_f64();
    let failed = results.iter().filter(|c| !c.passed).count();
    if args.json {
        let json = serde_json::json!({
            "cases": results,
            "passed": results.len() - failed,
            "failed": failed,
            "wall_s": wall_s,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&json)?)?;
    } else {
        write!(out, "{}", table_footer(&results))?;
        writeln!(out, "wall time {wall_s:.1} s")?;
    }
    out.flush()?;
    if failed > 0 {
        return Err(anyhow!(
            "{failed} of {} stability cases failed",
            results.len()
        ))
        .fail_as(Failure::Verification);
    }
    Ok(())
}
