//! `ins-cli live`: track a device on a serial port, or the simulated device
//! on a pseudo-terminal (`--sim`), with a live readout (`docs/live.md`).

use super::EngineArgs;
use super::simulate::{ErrorPreset, parse_scenario};
use crate::live::display::DisplayMode;
use crate::live::simdev::SimDevice;
use crate::live::{LiveOptions, SimRun};
use crate::sinks::SinkArgs;
use ins_core::sim::{Scenario, SimConfig};
use ins_serial::port::{DEFAULT_BAUD, PortSettings};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Arguments of `ins-cli live`.
#[derive(Debug, clap::Args)]
pub struct LiveArgs {
    /// Serial port of the device (`/dev/ttyACM0`, `/dev/rfcomm0`, ...).
    #[arg(required_unless_present = "sim", conflicts_with = "sim")]
    pub port: Option<String>,
    /// Run the simulated device on a pseudo-terminal instead: table, hand,
    /// step-and-stop, discontinuous, fluent, shaking or tumble.
    #[arg(long, value_name = "SCENARIO", value_parser = parse_scenario)]
    pub sim: Option<Scenario>,
    /// Baud rate (8N1).
    #[arg(long, default_value_t = DEFAULT_BAUD, value_name = "N")]
    pub baud: u32,
    /// Keep retrying while the port is absent at start (default: fail at once).
    #[arg(long)]
    pub wait: bool,
    /// Raw recording to write (replay it with `ins-cli replay`).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Trajectory CSV to write (one row per sample, as `replay --out`).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// JSON summary to write at the end.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// Plain status lines even on a terminal.
    #[arg(long)]
    pub plain: bool,
    /// Readout period, s.
    #[arg(long, default_value_t = 0.25, value_name = "S")]
    pub refresh: f64,
    /// Simulator seed (`--sim`).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub seed: u64,
    /// Simulator line rate, Hz (`--sim`; the thesis device sends about 86).
    #[arg(long, default_value_t = 86.0, value_name = "HZ")]
    pub rate: f64,
    /// Simulated duration, s (`--sim`; default: the scenario's).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Simulator speed-up: lines are sent this many times faster than real time (`--sim`).
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR")]
    pub speed: f64,
    /// Simulated sensor error levels (`--sim`).
    #[arg(long, value_enum, default_value = "calibrated")]
    pub errors: ErrorPreset,
    /// MCAP and rerun sinks (behind dropping queues: the engine never waits for them).
    #[command(flatten)]
    pub sinks: SinkArgs,
    /// Engine options.
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// Run the command.
pub fn run(args: LiveArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        args.refresh.is_finite() && args.refresh >= 0.02,
        "--refresh must be at least 0.02 s, got {}",
        args.refresh
    );
    let sim = match args.sim {
        Some(scenario) => {
            let mut cfg = SimConfig::new(scenario).with_seed(args.seed);
            cfg.rate_hz = args.rate;
            cfg.duration_s = args.duration;
            cfg.errors = args.errors.errors();
            let device = SimDevice::start(cfg, args.speed)?;
            Some(SimRun { device, scenario: scenario.name().into(), seed: args.seed, rate_hz: args.rate })
        }
        None => None,
    };
    let path = match (&sim, &args.port) {
        (Some(s), _) => s.device.path().to_string(),
        (None, Some(p)) => p.clone(),
        (None, None) => anyhow::bail!("give a PORT or --sim SCENARIO"),
    };
    let display = if args.plain || !std::io::stdout().is_terminal() {
        DisplayMode::Plain
    } else {
        DisplayMode::Terminal
    };
    if display == DisplayMode::Plain && sim.is_some() {
        eprintln!("simulated device on {path}");
    }
    let opts = LiveOptions {
        port: PortSettings::new(path).with_baud(args.baud),
        wait: args.wait,
        record: args.record,
        out: args.out,
        summary: args.summary,
        display: Some(display),
        refresh: Duration::from_secs_f64(args.refresh),
        engine: args.engine,
        sinks: args.sinks,
    };
    crate::live::run(opts, sim)
}
