//! `tprf mock-scope`: a simulated oscilloscope on a TCP port, speaking raw SCPI like port 5025.

use anyhow::{Context, Result, bail};
use clap::Args;
use std::io::Write;
use std::net::{SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use tprf::device::mock::server::{ServerLimits, serve};
use tprf::device::mock::signal::SignalModel;
use tprf::device::mock::{MockScope, MockSource};
use tprf::device::scope::Dialect;

#[derive(Args)]
pub struct MockScopeArgs {
    /// Address to listen on; port 0 picks a free port (printed on stdout).
    #[arg(long, default_value = "127.0.0.1:5025")]
    listen: SocketAddr,
    /// Scene whose light the scope sees (default: the built-in scenes/plane.json).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Sensor whose photodiode front end (pulse, quantum efficiency, aperture, transimpedance,
    /// low-pass) makes the scope's input, a preset name (scope-photodiode) or a sensor file with
    /// a scope readout (default: the mock's own small model). The scope's sampling, quantisation
    /// and noise stay the mock's.
    #[arg(long)]
    sensor: Option<String>,
    /// Command dialect: rigol, siglent, keysight or tektronix.
    #[arg(long, default_value = "rigol", value_parser = parse_dialect)]
    dialect: Dialect,
    /// Points per record.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=24_000_000))]
    points: u64,
    /// Seed of the simulated noise and of the render.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Connections served at once.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..=64))]
    max_connections: u64,
    /// Listen on an address other than loopback (anyone who can reach it can drive the mock).
    #[arg(long)]
    allow_remote: bool,
    /// Also write the bound port to this file (written whole, then renamed into place).
    #[arg(long)]
    port_file: Option<PathBuf>,
}

fn parse_dialect(text: &str) -> Result<Dialect, String> {
    Dialect::from_name(text)
        .ok_or_else(|| format!("{text:?}: use rigol, siglent, keysight or tektronix"))
}

pub fn run(args: MockScopeArgs) -> Result<()> {
    if !args.listen.ip().is_loopback() {
        if !args.allow_remote {
            bail!(
                "{}: not a loopback address; the mock accepts commands from anyone who can reach it, \
                 so pass --allow-remote to listen there",
                args.listen
            );
        }
        eprintln!(
            "warning: listening on {}: anyone who can reach this address can drive the mock scope",
            args.listen
        );
    }
    let model = SignalModel {
        seed: args.seed,
        ..SignalModel::default()
    };
    let sensor = args
        .sensor
        .as_deref()
        .map(tprf::sensor::load_sensor)
        .transpose()
        .context("loading the mock scope's sensor")?;
    let source = Arc::new(
        MockSource::from_scene_with_sensor(args.scene.as_deref(), model, sensor.as_ref())
            .context("preparing the mock scope's signal")?,
    );
    let listener = TcpListener::bind(args.listen)
        .with_context(|| format!("{}: cannot listen", args.listen))?;
    let bound = listener.local_addr()?;
    if let Some(path) = &args.port_file {
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        std::fs::write(&partial, format!("{}\n", bound.port()))
            .and_then(|()| std::fs::rename(&partial, path))
            .with_context(|| format!("{}: cannot write the port file", path.display()))?;
    }
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", bound.port())?;
        out.flush()?;
    }
    eprintln!(
        "mock {} scope ({} points, scene {}) listening on {bound}",
        args.dialect, args.points, source.provenance.scene
    );
    let dialect = args.dialect;
    let points = args.points as usize;
    let make = Arc::new(move || MockScope::new(dialect, source.clone(), points));
    let limits = ServerLimits {
        max_connections: args.max_connections as usize,
        idle_timeout: Duration::from_secs(300),
        write_timeout: Duration::from_secs(30),
    };
    serve(listener, make, limits, Arc::new(AtomicBool::new(false)))
        .context("serving the mock scope")?;
    Ok(())
}
