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
#[derive(Debug, Clone, Default, clap::Args)]
pub struct EngineArgs {
    /// Configuration file (TOML); fields not given keep their defaults.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Processing mode: the four of the thesis' Table 7.1 (uog, sillystatus,
    /// ann, ann-sillystatus), zupt, or eskf (the default: the error-state
    /// filter; docs/navigation.md).
    #[arg(long, value_name = "MODE", value_parser = mode_parser())]
    pub mode: Option<Mode>,
    /// SillyStatus threshold profile (default auto).
    #[arg(long, value_name = "PROFILE", value_parser = profile_parser())]
    pub profile: Option<Profile>,
    /// Where the unit is carried: `foot` (default) integrates with
    /// zero-velocity updates, `hand` sums the steps, `auto` decides from the
    /// dynamics (docs/handheld.md). Overrides `mount`.
    #[arg(long, value_name = "auto|foot|hand", value_parser = parse_mount)]
    pub mount: Option<ins_core::mount::Mount>,
    /// Body-axis alignment, Fusion style (e.g. PXNYNZ for a z-down sensor).
    #[arg(long, value_name = "MAP")]
    pub align: Option<ins_core::units::AxisMap>,
    /// Network model (`.npz`) for the ANN modes; overrides `ann.model`
    /// (default: the shipped `models/default.npz`, built into ins-cli).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Calibration file written by `ins-cli calibrate` (docs/calibration.md);
    /// overrides `calibration.file`.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
}

/// `--mode`: its values listed in the help and the error.
pub fn mode_parser() -> impl clap::builder::TypedValueParser<Value = Mode> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(Mode::ALL.map(Mode::name)).try_map(|s| s.parse::<Mode>())
}

fn profile_parser() -> impl clap::builder::TypedValueParser<Value = Profile> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(["auto", "handheld", "foot"]).try_map(|s| match s.as_str() {
        "auto" => Ok(Profile::Auto),
        "handheld" => Ok(Profile::Handheld),
        "foot" => Ok(Profile::Foot),
        _ => Err(format!("unknown profile {s:?}; expected auto, handheld or foot")),
    })
}

fn parse_mount(s: &str) -> Result<ins_core::mount::Mount, String> {
    use ins_core::mount::Mount;
    match s {
        "auto" => Ok(Mount::Auto),
        "foot" => Ok(Mount::Foot),
        "hand" => Ok(Mount::Hand),
        _ => Err(format!("unknown mount {s:?}; expected auto, foot or hand")),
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
        if let Some(m) = self.mount {
            cfg.mount = m;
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

/// `-o` on a command that writes a folder. `-o` names a file in every command
/// (`--out`); folders are `--out-dir`. The short flag is kept, hidden, only to
/// say so.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct NoShortOut {
    #[arg(short = 'o', hide = true, value_name = "DIR")]
    o: Option<PathBuf>,
}

impl NoShortOut {
    /// Refuse `-o DIR` with what to write instead.
    pub fn check(&self) -> anyhow::Result<()> {
        match &self.o {
            Some(p) => anyhow::bail!(
                "-o names a file (--out) in every command; this one writes a folder: --out-dir {}",
                p.display()
            ),
            None => Ok(()),
        }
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

/// The shipped network (`models/default.npz`), compiled into the binary so that
/// the ANN modes run from any folder and after `cargo install`: what the engine
/// uses when neither `--model` nor `ann.model` names a file.
pub const DEFAULT_MODEL: &[u8] = include_bytes!("../../../../models/default.npz");
/// The name of [`DEFAULT_MODEL`] in messages and summaries.
pub const DEFAULT_MODEL_NAME: &str = "embedded:models/default.npz";

/// Where the network comes from: `--model`, else `ann.model`, else the
/// embedded default when the configuration needs one.
fn model_path(args: &EngineArgs, cfg: &Config) -> Option<Option<PathBuf>> {
    match (&args.model, &cfg.ann.model) {
        (Some(p), _) => Some(Some(p.clone())),
        (None, Some(p)) => Some(Some(PathBuf::from(p))),
        (None, None) if cfg.needs_model() => Some(None),
        (None, None) => None,
    }
}

/// The name of the network that the engine runs (a path, or
/// [`DEFAULT_MODEL_NAME`]); `None` when the configuration uses none.
pub fn model_name(args: &EngineArgs, cfg: &Config) -> Option<String> {
    if !cfg.needs_model() {
        return None;
    }
    model_path(args, cfg)
        .map(|p| p.map_or_else(|| DEFAULT_MODEL_NAME.to_string(), |p| p.display().to_string()))
}

/// The network model named by `--model` or `ann.model`, else the embedded
/// [`DEFAULT_MODEL`] when the configuration needs one.
pub fn load_model(
    args: &EngineArgs,
    cfg: &Config,
) -> anyhow::Result<Option<std::sync::Arc<ins_core::tdnn::TdnnModel>>> {
    let model = match model_path(args, cfg) {
        None => return Ok(None),
        Some(None) => ins_core::tdnn::TdnnModel::from_npz(std::io::Cursor::new(DEFAULT_MODEL))
            .context(DEFAULT_MODEL_NAME)?,
        Some(Some(path)) => {
            let file = std::fs::File::open(&path)
                .with_context(|| format!("cannot open model {}", path.display()))?;
            ins_core::tdnn::TdnnModel::from_npz(std::io::BufReader::new(file))
                .with_context(|| format!("model {}", path.display()))?
        }
    };
    Ok(Some(std::sync::Arc::new(model)))
}

/// Build the engine for a configuration, with the network model when one is
/// given (`--model`, `ann.model`) and the embedded default otherwise.
pub fn build_engine(args: &EngineArgs, cfg: Config) -> anyhow::Result<ins_core::Engine> {
    let model = load_model(args, &cfg)?;
    Ok(ins_core::tdnn::engine_for(cfg, model)?)
}
