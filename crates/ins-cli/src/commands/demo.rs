//! `ins-cli demo`: the main job on the embedded default recording.
//!
//! Replays the MIT-licensed excerpt of x-io's foot-mounted walk compiled into
//! the binary (`data/xio_short_walk_excerpt.csv`), writing the trajectory and
//! the summary into a folder. Needs no file from outside.

use super::EngineArgs;
use super::replay::{ReplayArgs, replay};
use anyhow::Context;
use ins_serial::Format;
use std::path::PathBuf;
use std::process::ExitCode;

/// The embedded recording.
pub const EMBEDDED: &[u8] = include_bytes!("../../../../data/xio_short_walk_excerpt.csv");
/// Its name in messages and summaries.
pub const EMBEDDED_NAME: &str = "embedded:xio_short_walk_excerpt.csv";

/// Arguments of `ins-cli demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Folder for `demo_traj.csv` and `demo_summary.json`.
    #[arg(long, default_value = "out")]
    pub out_dir: PathBuf,
    /// (`-o` is refused: it names a file everywhere.)
    #[command(flatten)]
    pub no_short_out: super::NoShortOut,
    /// Engine options.
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// Run the command.
pub fn run(args: DemoArgs) -> anyhow::Result<ExitCode> {
    args.no_short_out.check()?;
    let cfg = args.engine.load()?;
    let rec = ins_serial::read_all(EMBEDDED, EMBEDDED_NAME, Format::Csv, &cfg.units)?;
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create {}", args.out_dir.display()))?;
    let out = args.out_dir.join("demo_traj.csv");
    let summary = args.out_dir.join("demo_summary.json");
    let replay_args = ReplayArgs {
        input: PathBuf::from(EMBEDDED_NAME),
        format: Format::Csv,
        out: Some(out.clone()),
        smoothed_out: None,
        summary: Some(summary.clone()),
        quiet: false,
        speed: None,
        start_time: None,
        sinks: Default::default(),
        engine: args.engine,
    };
    let code = replay(&rec, cfg, &replay_args)?;
    outln!("wrote {} and {}", out.display(), summary.display());
    Ok(code)
}
