//! `ins-cli config`: print the default configuration or check a file.

use anyhow::Context;
use ins_core::Config;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `ins-cli config`.
#[derive(Debug, clap::Args)]
pub struct ConfigArgs {
    /// Print the default configuration as TOML.
    #[arg(long, conflicts_with = "check")]
    pub default: bool,
    /// Validate a configuration file and print it with every default filled in.
    #[arg(long, value_name = "FILE")]
    pub check: Option<PathBuf>,
}

/// Run the command.
pub fn run(args: ConfigArgs) -> anyhow::Result<ExitCode> {
    let cfg = match &args.check {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
            Config::from_toml(&text).with_context(|| format!("{}", path.display()))?
        }
        None => Config::default(),
    };
    out!("{}", cfg.to_toml());
    Ok(ExitCode::SUCCESS)
}
