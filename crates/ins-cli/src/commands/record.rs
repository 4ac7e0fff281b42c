//! `ins-cli record`: store every line from a port with its host time
//! (`docs/input-formats.md`, raw recordings), so that `ins-cli replay` of the
//! file reproduces the live result exactly.

use super::EngineArgs;
use crate::live::LiveOptions;
use crate::live::display::DisplayMode;
use ins_serial::port::{DEFAULT_BAUD, PortSettings};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Arguments of `ins-cli record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// Serial port of the device.
    pub port: String,
    /// Raw recording to write.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub out: PathBuf,
    /// Baud rate (8N1).
    #[arg(long, default_value_t = DEFAULT_BAUD, value_name = "N")]
    pub baud: u32,
    /// Keep retrying while the port is absent at start.
    #[arg(long)]
    pub wait: bool,
    /// JSON summary to write at the end.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// Status line period, s.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub refresh: f64,
    /// Configuration file (TOML) of the engine behind the status line (units,
    /// start-up); the recording itself is the lines as they came.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

/// Run the command.
pub fn run(args: RecordArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(args.refresh.is_finite() && args.refresh >= 0.02, "--refresh must be at least 0.02 s");
    let opts = LiveOptions {
        port: PortSettings::new(args.port).with_baud(args.baud),
        wait: args.wait,
        record: Some(args.out),
        out: None,
        summary: args.summary,
        display: Some(DisplayMode::Plain),
        refresh: Duration::from_secs_f64(args.refresh),
        engine: EngineArgs { config: args.config, ..EngineArgs::default() },
        sinks: Default::default(),
    };
    crate::live::run(opts, None)
}
