//! `tprf mock-rig --text`: a simulated ams TMF882x rig on a pseudo-terminal, printing the ams
//! Arduino driver's text stream of histograms rendered from a scene through the `tmf8820`
//! preset; the terminal's path goes to standard output for other programs to open.
//! `tprf mock-rig --binary`: the same histograms from the firmware core of `firmware/` on the
//! simulated board, speaking tprf's rig protocol on the terminal.

use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct MockRigArgs {
    /// Speak the ams TMF882x Arduino text stream (`#Raw` and `#Obj` lines).
    #[arg(long, conflicts_with = "binary")]
    text: bool,
    /// Speak the framed binary protocol of tprf's own firmware: the firmware core runs against
    /// the simulated board (its TMF882x, pulser and interlock) and answers the host's requests
    /// (`tprf capture --dialect tprf-rig`).
    #[arg(long)]
    binary: bool,
    /// Scene the sensor sees, with 9 zones (default: the built-in scenes/tmf8820-plane.json).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The histogram sensor: a preset name or a sensor file with 128 bins and a sampled light.
    #[arg(long, default_value = tprf::mock::tmf882x_text::DEFAULT_SENSOR)]
    sensor: String,
    /// Seed of the render and of every frame's shot noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Frames per second (the real driver at 1 000 000 baud manages about 6: a frame is about
    /// 16 kB of text).
    #[arg(long, default_value_t = 10.0)]
    fps: f64,
    /// Stop after this many frames, once the host has left (default: stream until stopped).
    #[arg(long)]
    frames: Option<u64>,
    /// A fault to put in the stream, repeatable. --text: start:LINE, drop:FRAME:LINE,
    /// repeat:FRAME:LINE, corrupt:FRAME:LINE, garbage:FRAME:LINE, hang-up:FRAME:LINE (frames
    /// from 1, lines 1-31, line 31 the #Obj line). --binary: drop:SEQ, corrupt:SEQ, hang-up:SEQ
    /// (the histogram frame of that sequence number, from 0).
    #[arg(long = "fault")]
    faults: Vec<String>,
    /// Milliseconds between a host opening the port and the first byte (a serial open flushes
    /// the port, so bytes sent at once could be lost).
    #[arg(long, default_value_t = 250)]
    settle_ms: u64,
    /// Also write the terminal's path to this file (written whole, then renamed into place).
    #[arg(long)]
    path_file: Option<PathBuf>,
    /// --binary: also serve a mock scope (raw SCPI on this loopback port, 0 for any) whose
    /// trigger input is wired to the rig's trigger output: its single shots trigger only when
    /// the rig fires (`tprf capture --device TCPIP0::127.0.0.1::PORT::SOCKET --rig ASRL...`).
    #[arg(long)]
    scope_port: Option<u16>,
    /// --scope-port: the scope's dialect.
    #[arg(long, default_value = "rigol", value_parser = ["rigol", "siglent", "keysight", "tektronix"])]
    scope_dialect: String,
    /// --scope-port: the scene the scope's photodiode sees (default: the built-in plane).
    #[arg(long)]
    scope_scene: Option<PathBuf>,
    /// --scope-port: write the scope's port to this file (written whole).
    #[arg(long)]
    scope_port_file: Option<PathBuf>,
}

#[cfg(not(unix))]
pub fn run(_args: MockRigArgs) -> Result<()> {
    bail!("tprf mock-rig needs a pseudo-terminal pair, which this build has only on Unix")
}

#[cfg(unix)]
pub fn run(args: MockRigArgs) -> Result<()> {
    use std::time::Duration;
    use tprf::mock::pty_rig::{Ended, Event, Pacing, PtyRig, serve_text};
    use tprf::mock::text_faults::FaultPlan;
    use tprf::mock::tmf882x_text::TextRig;

    if args.binary {
        return run_binary(args);
    }
    if !args.text {
        bail!("give --text (the ams TMF882x text stream) or --binary (tprf's own rig protocol)");
    }
    if args.scope_port.is_some() {
        bail!("--scope-port is for --binary: the ams text stream's rig has no pulser to wire");
    }
    let faults = args
        .faults
        .iter()
        .map(|f| tprf::mock::text_faults::TextFault::parse(f))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow::anyhow!("--fault: {e}"))?;
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 1000.0) {
        bail!(
            "--fps {}: give a rate above 0 and at most 1000 frames per second",
            args.fps
        );
    }
    let sensor = tprf::sensor::load_sensor(&args.sensor)
        .with_context(|| format!("loading the mock rig's sensor {:?}", args.sensor))?;
    let rig = TextRig::render(args.scene.as_deref(), &sensor, args.seed)
        .context("preparing the mock rig's histograms")?;
    let mut pty = PtyRig::open().context("opening a pseudo-terminal pair")?;
    announce(&pty, &args)?;
    eprintln!(
        "mock TMF882x rig (ams text stream, scene {}, sensor {}, seed {}, {} frames/s{}) on {}: \
         open ASRL{}::1000000::INSTR",
        rig.scene,
        rig.sensor,
        rig.seed,
        args.fps,
        if args.faults.is_empty() {
            String::new()
        } else {
            format!(", {} faults", args.faults.len())
        },
        pty.path(),
        pty.path()
    );
    // Ctrl-C ends the stream between frames; the pty closes as the process ends.
    let stop = stop_flag();
    let pacing = Pacing {
        frames_per_second: args.fps,
        frames: args.frames,
        settle: Duration::from_millis(args.settle_ms),
    };
    let ended = serve_text(
        &mut pty,
        &rig,
        &FaultPlan::new(faults),
        &pacing,
        &stop,
        &mut |event| match event {
            Event::HostArrived { next_frame } => {
                eprintln!("host connected: streaming from frame {next_frame}")
            }
            Event::HostLeft { frame } => eprintln!("host left during frame {frame}"),
        },
    )
    .context("serving the mock rig")?;
    match ended {
        Ended::AllSent { frames } => eprintln!("sent {frames} frames; the host has left"),
        Ended::HungUp { frame } => eprintln!("hung up after frame {frame}'s last line (--fault)"),
        Ended::Stopped { frames } => eprintln!("stopped after {frames} frames"),
    }
    Ok(())
}

/// `--scope-port`: a mock scope on a loopback port, on threads of its own, its trigger input on
/// the returned wire (which the rig's pulser drives).
#[cfg(unix)]
fn serve_wired_scope(
    args: &MockRigArgs,
    port: u16,
) -> Result<tprf::mock::trigger_line::TriggerLine> {
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;
    use tprf::device::scope::Dialect;
    use tprf::mock::MockScope;
    use tprf::mock::server::{ServerLimits, serve};
    use tprf::mock::source::MockSource;
    use tprf::mock::trigger_line::TriggerLine;
    let dialect = Dialect::ALL
        .into_iter()
        .find(|d| d.name() == args.scope_dialect)
        .with_context(|| format!("--scope-dialect {}: not a dialect", args.scope_dialect))?;
    let source = Arc::new(
        MockSource::from_scene(args.scope_scene.as_deref(), args.seed)
            .context("preparing the wired mock scope's signal")?,
    );
    let listener = std::net::TcpListener::bind(("127.0.0.1", port))
        .with_context(|| format!("127.0.0.1:{port}: cannot listen"))?;
    let bound = listener.local_addr()?.port();
    if let Some(path) = &args.scope_port_file {
        tprf::files::write_atomically(path, format!("{bound}\n").as_bytes())
            .context("cannot write the scope's port file")?;
    }
    let line = TriggerLine::new();
    let wired = line.clone();
    let make = Arc::new(move || {
        MockScope::new(dialect, source.clone(), 10_000).with_trigger_line(wired.clone())
    });
    eprintln!(
        "mock {dialect} scope wired to the rig's trigger output: TCPIP0::127.0.0.1::{bound}::SOCKET"
    );
    std::thread::spawn(move || {
        if let Err(e) = serve(
            listener,
            make,
            ServerLimits::default(),
            Arc::new(AtomicBool::new(false)),
        ) {
            eprintln!("mock-rig: the wired scope's listener failed: {e}");
        }
    });
    Ok(line)
}

/// Say where the terminal is: on standard output, and in `--path-file` if asked (written
/// whole, then renamed into place).
#[cfg(unix)]
fn announce(pty: &tprf::mock::pty_rig::PtyRig, args: &MockRigArgs) -> Result<()> {
    use std::io::Write;
    if let Some(path) = &args.path_file {
        // Through the one atomic writer: a fixed `.partial` name written with a plain create
        // followed a link planted there.
        tprf::files::write_atomically(path, format!("{}\n", pty.path()).as_bytes())
            .context("cannot write the path file")?;
    }
    let mut out = super::stdout::stdout();
    writeln!(out, "{}", pty.path())?;
    out.flush()?;
    Ok(())
}

/// The ^C flag the servers poll, set from the process's one Ctrl-C flag.
#[cfg(unix)]
fn stop_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;
    super::interrupt::poll_instead();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    std::thread::spawn(move || {
        while !super::interrupt::requested() {
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        flag.store(true, std::sync::atomic::Ordering::SeqCst);
    });
    stop
}

/// `--binary`: the firmware core on the simulated board behind the terminal.
#[cfg(unix)]
fn run_binary(args: MockRigArgs) -> Result<()> {
    use std::sync::Arc;
    use std::time::Duration;
    use tprf::mock::pty_rig::{BinaryEnded, BinaryEvent, PtyRig, serve_binary};
    use tprf::mock::rig::BinaryRig;
    use tprf::mock::rig_faults::{RigFault, RigFaults};
    use tprf::mock::tmf882x_text::TextRig;

    let faults = args
        .faults
        .iter()
        .map(|f| RigFault::parse(f))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow::anyhow!("--fault: {e}"))?;
    if args.frames.is_some() {
        bail!("--frames is for --text: in --binary mode the host asks for the stream it wants");
    }
    let trigger_line = match args.scope_port {
        Some(port) => Some(serve_wired_scope(&args, port)?),
        None => None,
    };
    let sensor = tprf::sensor::load_sensor(&args.sensor)
        .with_context(|| format!("loading the mock rig's sensor {:?}", args.sensor))?;
    let histograms = TextRig::render(args.scene.as_deref(), &sensor, args.seed)
        .context("preparing the mock rig's histograms")?;
    let mut pty = PtyRig::open().context("opening a pseudo-terminal pair")?;
    announce(&pty, &args)?;
    eprintln!(
        "mock tprf rig (firmware core on the simulated board, binary protocol, scene {}, sensor \
         {}, seed {}{}) on {}: open ASRL{}::INSTR with --dialect tprf-rig",
        histograms.scene,
        histograms.sensor,
        histograms.seed,
        if faults.is_empty() {
            String::new()
        } else {
            format!(", {} faults", faults.len())
        },
        pty.path(),
        pty.path()
    );
    let stop = stop_flag();
    let mut rig = BinaryRig::new(Arc::new(histograms), RigFaults::new(faults));
    if let Some(line) = trigger_line {
        rig = rig.with_trigger_line(line);
    }
    let ended = serve_binary(
        &mut pty,
        &mut rig,
        Duration::from_millis(args.settle_ms),
        &stop,
        &mut |event| match event {
            BinaryEvent::HostArrived { host } => eprintln!("host {host} connected"),
            BinaryEvent::HostLeft { host } => eprintln!("host {host} left"),
        },
    )
    .context("serving the mock rig")?;
    match ended {
        BinaryEnded::HungUp => eprintln!("hung up (--fault)"),
        BinaryEnded::Stopped => eprintln!("stopped"),
    }
    Ok(())
}
