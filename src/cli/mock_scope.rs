//! `tprf mock-scope`: a simulated oscilloscope on a TCP port, speaking raw SCPI as the real
//! instrument's LAN socket does (on its port by default: DS1000Z 5555, SDS and InfiniiVision
//! 5025, MSO4/5/6 4000), and on request as a VXI-11 instrument (portmapper on TCP and UDP,
//! core and abort channels), a HiSLIP server and a DNS-SD responder advertising them, the same
//! scope behind each.

use anyhow::{Context, Result, bail};
use clap::Args;
use std::io::Write;
use std::net::{SocketAddr, TcpListener, UdpSocket};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use tprf::device::scope::Dialect;
use tprf::mock::hislip_server::serve_hislip;
use tprf::mock::mdns_responder::{Advertisement, serve_mdns};
use tprf::mock::server::{Instrument, InstrumentFactory, ServerLimits, serve};
use tprf::mock::source::FrontEnd;
use tprf::mock::udp_portmapper::serve_portmapper_udp;
use tprf::mock::vxi11_server::serve_vxi11;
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
    /// Also serve VXI-11, the portmapper on this port (real instruments: 111, which needs root;
    /// 0 picks a free port) and the core and abort channels on free ports. The ports are printed
    /// on stdout as `vxi11 PORTMAPPER CORE ABORT`.
    #[arg(long)]
    vxi11_port: Option<u16>,
    /// Also answer DNS-SD queries for the services served (`_scpi-raw._tcp`, and
    /// `_vxi-11._tcp` and `_hislip._tcp` when on) on this UDP port at the listen address, as
    /// an mDNS responder answering one-shot queries by unicast (real instruments: 5353 on the
    /// group 224.0.0.251; the mock joins no group, so the machine's own responder is left
    /// alone); 0 picks a free port, printed on stdout as `mdns PORT`.
    #[arg(long)]
    mdns_port: Option<u16>,
    /// Also write `PORTMAPPER CORE ABORT` to this file (written whole, then renamed into place).
    #[arg(long, requires = "vxi11_port")]
    vxi11_port_file: Option<PathBuf>,
    /// Also serve HiSLIP on this port (real instruments: 4880; 0 picks a free port), printed on
    /// stdout as `hislip PORT`.
    #[arg(long)]
    hislip_port: Option<u16>,
    /// Also write the HiSLIP port to this file (written whole, then renamed into place).
    #[arg(long, requires = "hislip_port")]
    hislip_port_file: Option<PathBuf>,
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
    let bind_extra = |port: u16| -> Result<TcpListener> {
        let address = SocketAddr::new(listen.ip(), port);
        TcpListener::bind(address).with_context(|| format!("{address}: cannot listen"))
    };
    let vxi11_listeners = match args.vxi11_port {
        Some(port) => Some((bind_extra(port)?, bind_extra(0)?, bind_extra(0)?)),
        None => None,
    };
    let hislip_listener = args.hislip_port.map(bind_extra).transpose()?;
    let mut lan_lines = Vec::new();
    // What the mDNS responder advertises: the raw socket, then each LAN protocol served.
    let mut advertised: Vec<(&'static str, u16)> = vec![("_scpi-raw._tcp", bound.port())];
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
    let stop = Arc::new(AtomicBool::new(false));
    let instrument: InstrumentFactory = {
        let make = make.clone();
        Arc::new(move || Box::new(make()) as Box<dyn Instrument>)
    };
    if let Some((mapper, core, abort)) = vxi11_listeners {
        let ports = serve_vxi11(
            mapper,
            core,
            abort,
            instrument.clone(),
            limits,
            stop.clone(),
        )
        .context("serving VXI-11")?;
        // The portmapper answers on UDP too, at the same port, as a real one does: what a
        // VXI-11 broadcast scan asks.
        let udp_address = SocketAddr::new(listen.ip(), ports.portmapper);
        let udp = UdpSocket::bind(udp_address)
            .with_context(|| format!("{udp_address} (UDP): cannot listen"))?;
        {
            let stop = stop.clone();
            std::thread::spawn(move || {
                if let Err(e) = serve_portmapper_udp(udp, ports, stop) {
                    eprintln!("mock-scope: the UDP portmapper failed: {e}");
                }
            });
        }
        advertised.push(("_vxi-11._tcp", ports.portmapper));
        let text = format!("{} {} {}", ports.portmapper, ports.core, ports.abort);
        if let Some(path) = &args.vxi11_port_file {
            tprf::files::write_atomically(path, format!("{text}\n").as_bytes())
                .context("cannot write the VXI-11 port file")?;
        }
        eprintln!(
            "VXI-11 (TCPIP0::{ip},{core}::inst0::INSTR, or through the portmapper on {mapper}: TPRF_VXI11_PORTMAPPER_PORT={mapper})",
            ip = listen.ip(),
            core = ports.core,
            mapper = ports.portmapper
        );
        lan_lines.push(format!("vxi11 {text}"));
    }
    if let Some(listener) = hislip_listener {
        let port = listener.local_addr()?.port();
        if let Some(path) = &args.hislip_port_file {
            tprf::files::write_atomically(path, format!("{port}\n").as_bytes())
                .context("cannot write the HiSLIP port file")?;
        }
        eprintln!("HiSLIP (TCPIP0::{}::hislip0,{port}::INSTR)", listen.ip());
        lan_lines.push(format!("hislip {port}"));
        advertised.push(("_hislip._tcp", port));
        let (instrument, stop) = (instrument.clone(), stop.clone());
        std::thread::spawn(move || {
            if let Err(e) = serve_hislip(listener, instrument, limits, stop) {
                eprintln!("mock-scope: HiSLIP listener failed: {e}");
            }
        });
    }
    if let Some(port) = args.mdns_port {
        let address = SocketAddr::new(listen.ip(), port);
        let socket = UdpSocket::bind(address)
            .with_context(|| format!("{address} (UDP): cannot answer mDNS there"))?;
        let port = socket.local_addr()?.port();
        let ad = Advertisement {
            instance: format!("tprf mock {}", hardware.model),
            host: "tprf-mock-scope.local".into(),
            address: match listen.ip() {
                std::net::IpAddr::V4(ip) => Some(ip),
                std::net::IpAddr::V6(_) => None,
            },
            services: advertised.clone(),
        };
        eprintln!("mDNS (DNS-SD one-shot queries answered on UDP {address}, port {port})");
        lan_lines.push(format!("mdns {port}"));
        let stop = stop.clone();
        std::thread::spawn(move || {
            if let Err(e) = serve_mdns(socket, ad, stop) {
                eprintln!("mock-scope: the mDNS responder failed: {e}");
            }
        });
    }
    {
        let mut out = super::stdout::stdout();
        writeln!(out, "{}", bound.port())?;
        for line in &lan_lines {
            writeln!(out, "{line}")?;
        }
        out.flush()?;
    }
    serve(listener, make, limits, stop).context("serving the mock scope")?;
    Ok(())
}
