//! One module per subcommand, plus the option groups they share.

pub mod config;
pub mod demo;
pub mod eval;
pub mod replay;
pub mod report;
pub mod simulate;

use anyhow::Context;
use ins_core::Config;
use ins_core::config::{Mode, Profile};
use std::path::PathBuf;

/// Options shared by every command that runs the engine.
#[derive(Debug, Clone, clap::Args)]
pub struct EngineArgs {
    /// Configuration file (TOML); fields not given keep their defaults.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Processing mode (Table 7.1 of the thesis, plus zupt).
    #[arg(long, value_name = "MODE", value_parser = parse_mode)]
    pub mode: Option<Mode>,
    /// SillyStatus threshold profile.
    #[arg(long, value_name = "auto|handheld|foot", value_parser = parse_profile)]
    pub profile: Option<Profile>,
    /// Body-axis alignment, Fusion style (e.g. PXNYNZ for a z-down sensor).
    #[arg(long, value_name = "MAP")]
    pub align: Option<ins_core::units::AxisMap>,
}

fn parse_mode(s: &str) -> Result<Mode, String> {
    s.parse()
}

fn parse_profile(s: &str) -> Result<Profile, String> {
    match s {
        "auto" => Ok(Profile::Auto),
        "handheld" => Ok(Profile::Handheld),
        "foot" => Ok(Profile::Foot),
        _ => Err(format!("unknown profile {s:?}; expected auto, handheld or foot")),
    }
}

impl EngineArgs {
    /// The configuration: defaults, then the file, then the command-line overrides.
    pub fn load(&self) -> anyhow::Result<Config> {
        let mut cfg = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read configuration {}", path.display()))?;
                Config::from_toml(&text).with_context(|| format!("{}", path.display()))?
            }
            None => Config::default(),
        };
        if let Some(m) = self.mode {
            cfg.mode = m;
        }
        if let Some(p) = self.profile {
            cfg.detector.profile = p;
        }
        if let Some(a) = self.align {
            cfg.alignment.body = a;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// Build the engine for a configuration (the place where network models will be
/// loaded for the ANN modes).
pub fn build_engine(_args: &EngineArgs, cfg: Config) -> anyhow::Result<ins_core::Engine> {
    Ok(ins_core::Engine::new(cfg)?)
}
