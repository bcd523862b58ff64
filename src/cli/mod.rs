//! Command-line parsing and dispatch; one file per subcommand.

mod calibrate;
mod capture;
mod capture_pulsed;
mod capture_rig;
mod capture_text;
mod check;
mod compare;
mod compare_sweep;
mod compare_sweep_geometry;
mod compare_sweep_unit;
mod convergence;
mod devices;
mod exit;
mod export;
mod import;
mod interrupt;
mod merge;
mod mock_rig;
mod mock_scope;
mod preflight;
mod render;
mod replay;
mod sense;
mod shard;
mod shared_args;
mod stability;
mod stdout;
mod summary;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "tprf",
    version,
    about = "Transient rendering: how a pulse of light reaches a sensor over time"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene's transient response (TPRF) and write or summarise it.
    Render(render::RenderArgs),
    /// Validate a scene and print what a render would compute.
    Check(check::CheckArgs),
    /// Error against run time: render with each method at increasing effort, measure against a
    /// reference, write a CSV table and an SVG plot.
    Convergence(convergence::ConvergenceArgs),
    /// Run the numerical stability suite: stiff and extreme cases with the invariant each must
    /// keep, printed as a table.
    Stability(stability::StabilityArgs),
    /// Put a capture beside its simulation: render what each record can see, run it through the
    /// sensor model, fit gain, floor and time offset, and write report.json and report.html.
    /// With no --capture, first records one from the built-in mock rig.
    Compare(compare::CompareArgs),
    /// Fit a sensor's calibration to a real capture and score the forward model against it.
    Calibrate(calibrate::CalibrateArgs),
    /// Run a rendered TPRF (JSON) through a sensor model and write what the sensor reports.
    Sense(sense::SenseArgs),
    /// Put the shards of one path render (`render --shard K/N -o PART.json`) back together:
    /// the same bits as one run.
    Merge(merge::MergeArgs),
    /// Serve a simulated oscilloscope on a TCP port (raw SCPI, on the real instrument's port), its waveform
    /// rendered from a scene.
    MockScope(mock_scope::MockScopeArgs),
    /// Serve a simulated TMF882x rig on a pseudo-terminal (--text: the ams Arduino driver's
    /// text stream; --binary: tprf's own firmware core on a simulated board), its histograms
    /// rendered from a scene; the terminal's path is printed.
    MockRig(mock_rig::MockRigArgs),
    /// Record shots from a scope into a capture bundle (capture.json, CSV and raw bytes per shot),
    /// or histogram frames from an ams TMF882x rig's text stream (--dialect tmf882x-text) or
    /// from tprf's own rig firmware (--dialect tprf-rig).
    Capture(capture::CaptureArgs),
    /// Verify a recorded capture and summarise it, or re-export it through the replay device.
    Replay(replay::ReplayArgs),
    /// Turn a measurement from another tool (TMF8820 JSON, ams TMF882x text log, sigrok CSV or
    /// .sr, plain CSV) into a capture bundle.
    Import(import::ImportArgs),
    /// Write a scope capture in another tool's format: a sigrok session (.sr), one analog channel
    /// per shot.
    Export(export::ExportArgs),
    /// List the instruments this machine can reach (USB, serial, simulated) with the resource
    /// strings that open them.
    Devices(devices::DevicesArgs),
}

/// Parse, run, and map the outcome to an exit code (table in `exit.rs` and README.md); a command
/// line that does not parse exits from `Cli::parse` with clap's code 2.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    interrupt::install();
    let result = match cli.command {
        Command::Render(args) => render::run(args),
        Command::Check(args) => check::run(args),
        Command::Convergence(args) => convergence::run(args),
        Command::Stability(args) => stability::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Sense(args) => sense::run(args),
        Command::Merge(args) => merge::run(args),
        Command::MockScope(args) => mock_scope::run(args),
        Command::MockRig(args) => mock_rig::run(args),
        Command::Capture(args) => capture::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Import(args) => import::run(args),
        Command::Export(args) => export::run(args),
        Command::Devices(args) => devices::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) if stdout::is_stdout_closed(&err) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", exit::message(&err));
            ExitCode::from(exit::kind_of(&err).code())
        }
    }
}
