//! Flags that several subcommands take with the same meaning, declared once and flattened into
//! each (`#[command(flatten)]`), so their names, defaults and help cannot drift apart.

use anyhow::{Context, Result};
use clap::Args;

/// `--threads`: how many workers render (render, convergence).
#[derive(Args)]
pub struct ThreadArgs {
    /// Worker threads (default: one per core; at most 1024).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    threads: Option<u16>,
}

impl ThreadArgs {
    /// A worker pool of the requested size.
    pub fn pool(&self) -> Result<rayon::ThreadPool> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads.map_or(0, usize::from))
            .build()
            .context("cannot start the worker threads")
    }
}

/// `--memory-limit-mib`: the largest result a command accepts (render, check, convergence).
#[derive(Args)]
pub struct MemoryArgs {
    /// Refuse a scene whose result would need more memory than this, MiB.
    #[arg(long, default_value_t = tprf::scene::DEFAULT_MEMORY_LIMIT_BYTES >> 20)]
    memory_limit_mib: u64,
}

impl MemoryArgs {
    pub fn bytes(&self) -> u64 {
        self.memory_limit_mib.saturating_mul(1 << 20)
    }
}

/// The cells method's discretisation (render, check).
#[derive(Args)]
pub struct CellsArgs {
    /// Cells method: longest patch edge, metres.
    #[arg(long, default_value_t = 0.125)]
    pub cell_size: f64,
    /// Cells method: eye directions per pixel along each side of the pixel.
    #[arg(long, default_value_t = 64)]
    pub eye_grid: usize,
}

/// `--tol`: the cells method's stop rule (render, convergence).
#[derive(Args)]
pub struct ToleranceArgs {
    /// Cells method: stop when the bound on the remaining bounces is below this fraction of the
    /// result.
    #[arg(long, default_value_t = 1e-4)]
    pub tol: f64,
}
