//! One module per subcommand, plus the option groups they share.

pub mod calibrate;
pub mod config;
pub mod demo;
pub mod eval;
pub mod experiments;
pub mod field;
pub mod live;
pub mod mcap;
pub mod record;
pub mod replay;
pub mod report;
pub mod simulate;
pub mod train;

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
    /// Network model (`.npz`) for the ANN modes; overrides `ann.model`.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Calibration file written by `ins-cli calibrate` (docs/calibration.md);
    /// overrides `calibration.file`.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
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
        let cal = self.calibration.clone().or_else(|| cfg.calibration.file.as_ref().map(PathBuf::from));
        if let Some(path) = cal {
            load_calibration(&path, &mut cfg)?;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// Read a calibration file into the configuration.
pub fn load_calibration(path: &std::path::Path, cfg: &mut Config) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read calibration {}", path.display()))?;
    let file = ins_core::calibration_file::CalibrationFile::from_toml(&text)
        .with_context(|| format!("{}", path.display()))?;
    file.apply_to(cfg).with_context(|| format!("{}", path.display()))?;
    Ok(())
}

/// The network model named by `--model` or `ann.model`, if any.
pub fn load_model(
    args: &EngineArgs,
    cfg: &Config,
) -> anyhow::Result<Option<std::sync::Arc<ins_core::tdnn::TdnnModel>>> {
    let path = match (&args.model, &cfg.ann.model) {
        (Some(p), _) => p.clone(),
        (None, Some(p)) => PathBuf::from(p),
        (None, None) => return Ok(None),
    };
    let file = std::fs::File::open(&path).with_context(|| format!("cannot open model {}", path.display()))?;
    let model = ins_core::tdnn::TdnnModel::from_npz(std::io::BufReader::new(file))
        .with_context(|| format!("model {}", path.display()))?;
    Ok(Some(std::sync::Arc::new(model)))
}

/// Build the engine for a configuration, with the network model when one is
/// given (`--model`, `ann.model`); the ANN modes fail with a clear message
/// without one.
pub fn build_engine(args: &EngineArgs, cfg: Config) -> anyhow::Result<ins_core::Engine> {
    let model = load_model(args, &cfg)?;
    Ok(ins_core::tdnn::engine_for(cfg, model)?)
}
