//! `tprf mock-scope`: a simulated oscilloscope on a TCP port, speaking raw SCPI as the real
//! instrument's LAN socket does (on its port by default: DS1000Z 5555, SDS and InfiniiVision
//! 5025, MSO4/5/6 4000).

use anyhow::{Context, Result, bail};
use clap::Args;
use std::io::Write;
use std::net::{SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use tprf::device::scope::Dialect;
use tprf::mock::server::{ServerLimits, serve};
use tprf::mock::source::FrontEnd;
use tprf::mock::{MockScope, MockSource};

#[derive(Args)]
pub struct MockScopeArgs {
    /// Address to listen on (default: loopback on the real instrument's raw SCPI port, rigol
    /// 5555, siglent and keysight 5025, tektronix 4000); port 0 picks a free port (printed on
    /// stdout).
    #[arg(long)]
    listen: Option<SocketAddr>,
    /// Scene whose light the scope sees (default: the built-in scenes/plane.json).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Sensor whose photodiode front end (pulse, quantum efficiency, aperture, transimpedance,
    /// low-pass) makes the scope's input: a preset name or a sensor file with a scope readout.
    /// The scope's sampling, quantisation and noise are the mock's: they follow its settings.
    #[arg(long, default_value = tprf::mock::source::DEFAULT_SENSOR)]
    sensor: String,
    /// The scale channels start at, volts per division, or `auto`: the 1-2-5 step at which
    /// the rendered pulse's peak spans at most 3 divisions (a client's scale command overrides it).
    #[arg(long, default_value = "auto", value_parser = parse_scale)]
    volts_per_div: Scale,
    /// Command dialect: rigol, siglent, keysight or tektronix.
    #[arg(long, default_value = "rigol", value_parser = parse_dialect)]
    dialect: Dialect,
    /// Memory depth: the most points per record (at most the instrument's: DS1054Z 24 M,
    /// SDS1202X-E 14 M, DSOX3024T 4 M, MSO44 31.25 M). Fast time bases give fewer points, at
    /// the instrument's top rate, as on the real scope.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=31_250_000))]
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
    /// For testing a client's error checks: `N:CODE,"TEXT"` puts that entry in the error
    /// queue of every connection once its shot N is armed (`1:-310,"System error"`).
    #[arg(long, value_parser = parse_injected_error)]
    error_after_shot: Option<(u64, String)>,
}

fn parse_injected_error(text: &str) -> Result<(u64, String), String> {
    let problem = || format!("{text:?}: give SHOT:CODE,\"TEXT\", e.g. 1:-310,\"System error\"");
    let (shot, message) = text.split_once(':').ok_or_else(problem)?;
    let shot: u64 = shot.trim().parse().map_err(|_| problem())?;
    let code = message.split(',').next().unwrap_or("").trim();
    if shot == 0 || code.parse::<i32>().map_or(true, |c| c == 0) || !message.contains(',') {
        return Err(problem());
    }
    Ok((shot, message.trim().to_string()))
}

#[derive(Debug, Clone, Copy)]
enum Scale {
    Auto,
    VoltsPerDiv(f64),
}

fn parse_scale(text: &str) -> Result<Scale, String> {
    if text.eq_ignore_ascii_case("auto") {
        return Ok(Scale::Auto);
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(Scale::VoltsPerDiv(v)),
        _ => Err(format!(
            "{text:?}: give `auto` or a positive number of volts per division"
        )),
    }
}

fn parse_dialect(text: &str) -> Result<Dialect, String> {
    Dialect::from_name(text)
        .ok_or_else(|| format!("{text:?}: use rigol, siglent, keysight or tektronix"))
}

pub fn run(args: MockScopeArgs) -> Result<()> {
    let listen = args
        .listen
        .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], args.dialect.raw_socket_port())));
    if !listen.ip().is_loopback() {
        if !args.allow_remote {
            bail!(
                "{}: not a loopback address; the mock accepts commands from anyone who can reach it, \
                 so pass --allow-remote to listen there",
                listen
            );
        }
        eprintln!(
            "warning: listening on {listen}: anyone who can reach this address can drive the mock scope"
        );
    }
    let hardware = tprf::mock::hardware::hardware(args.dialect);
    if args.points as usize > hardware.max_record_points {
        bail!(
            "--points {}: a {} holds at most {} points per record",
            args.points,
            hardware.model,
            hardware.max_record_points
        );
    }
    if let Scale::VoltsPerDiv(v) = args.volts_per_div
        && !(hardware.min_volts_per_div..=hardware.max_volts_per_div).contains(&v)
    {
        bail!(
            "--volts-per-div {v}: a {} offers {} to {} V/div",
            hardware.model,
            hardware.min_volts_per_div,
            hardware.max_volts_per_div
        );
    }
    let sensor = tprf::sensor::load_sensor(&args.sensor)
        .with_context(|| format!("loading the mock scope's sensor {:?}", args.sensor))?;
    let source = Arc::new(
        MockSource::render(
            args.scene.as_deref(),
            &FrontEnd::Sensor(Box::new(sensor)),
            args.seed,
        )
        .context("preparing the mock scope's signal")?,
    );
    let listener = TcpListener::bind(listen).with_context(|| format!("{listen}: cannot listen"))?;
    let bound = listener.local_addr()?;
    if let Some(path) = &args.port_file {
        // Whole or absent, so a script polling for it never reads half a number.
        tprf::files::write_atomically(path, format!("{}\n", bound.port()).as_bytes())
            .context("cannot write the port file")?;
    }
    {
        let mut out = super::stdout::stdout();
        writeln!(out, "{}", bound.port())?;
        out.flush()?;
    }
    let dialect = args.dialect;
    let points = args.points as usize;
    let scale = args.volts_per_div;
    let scene = source.provenance.scene.clone();
    let injected = args.error_after_shot.clone();
    let make = Arc::new(move || {
        let mut scope = MockScope::new(dialect, source.clone(), points);
        if let Some((shot, message)) = &injected {
            scope = scope.with_error_after_shot(*shot, message.clone());
        }
        match scale {
            Scale::Auto => scope,
            Scale::VoltsPerDiv(v) => scope.with_power_on_scale(v),
        }
    });
    eprintln!(
        "mock {} scope ({}: at most {} points at {} GSa/s, {} V/div, scene {}, sensor {}) listening on {bound}",
        args.dialect,
        hardware.model,
        args.points,
        hardware.max_sample_rate_hz / 1e9,
        make().power_on_volts_per_div(),
        scene,
        args.sensor
    );
    let limits = ServerLimits {
        max_connections: args.max_connections as usize,
        ..ServerLimits::default()
    };
    serve(listener, make, limits, Arc::new(AtomicBool::new(false)))
        .context("serving the mock scope")?;
    Ok(())
}
