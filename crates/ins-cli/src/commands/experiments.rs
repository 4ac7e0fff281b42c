//! `ins-cli experiments`: the thesis' chapter 8 regenerated on simulated
//! recordings (`ins_core::experiments`): the time tables of cases I–V (the
//! shape of Tables 8.1–8.6), Tables 8.7 and 8.8 (step and stop), the positions
//! of case IV, a summary and the targets. Printed, and with
//! `--out-dir` written as one CSV and one Markdown file per table plus
//! `experiments.md` with all of them. The command only translates arguments and
//! writes files; every number comes from `ins_core::experiments`.

use super::simulate::SensorArgs;
use anyhow::Context;
use ins_core::Config;
use ins_core::config::Mode;
use ins_core::experiments::{self, Case, Settings};
use ins_core::tdnn::TdnnModel;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

/// The network detector used for the ANN modes when `--model` is not given:
/// a TDNN trained on simulated hand-held recordings with the button labels, as
/// the thesis trained its own (models/README.md gives the command).
pub static SIM_HANDHELD_MODEL: &[u8] = include_bytes!("../../../../models/sim-handheld.npz");

/// Arguments of `ins-cli experiments`.
#[derive(Debug, clap::Args)]
pub struct ExperimentsArgs {
    /// Folder for one CSV and one Markdown file per table (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// (`-o` is refused: it names a file everywhere.)
    #[command(flatten)]
    pub no_short_out: super::NoShortOut,
    /// Seed of the simulated recordings.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub seed: u64,
    /// Cases to run (I..VI, 1..6 or scenario names), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "I,II,III,IV,V,VI", value_parser = parse_case)]
    pub cases: Vec<Case>,
    /// Modes to run, comma-separated; the configuration's own mode (default
    /// eskf) is always run for the targets.
    #[arg(long, value_delimiter = ',', default_value = "uog,sillystatus,ann-sillystatus,eskf", value_parser = super::mode_parser())]
    pub modes: Vec<Mode>,
    /// Length of every recording, s (default: 120 s or the scenario's script
    /// if longer). Shorter runs faster and drops the later times and blocks.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Network model for the ANN modes (default: the embedded simulated hand-held model).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Engine configuration (TOML); each run sets its own mode.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Sensor error levels and tremor of the simulator.
    #[command(flatten)]
    pub sensor: SensorArgs,
    /// Print only the summary and the targets.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

fn parse_case(s: &str) -> Result<Case, String> {
    s.parse()
}

fn load_model(path: Option<&PathBuf>) -> anyhow::Result<Arc<TdnnModel>> {
    let model = match path {
        Some(p) => {
            let f = std::fs::File::open(p).with_context(|| format!("cannot open model {}", p.display()))?;
            TdnnModel::from_npz(std::io::BufReader::new(f))
                .with_context(|| format!("model {}", p.display()))?
        }
        None => TdnnModel::from_npz(std::io::Cursor::new(SIM_HANDHELD_MODEL))
            .context("embedded model models/sim-handheld.npz")?,
    };
    Ok(Arc::new(model))
}

/// Run the command.
pub fn run(args: ExperimentsArgs) -> anyhow::Result<ExitCode> {
    args.no_short_out.check()?;
    let config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read configuration {}", path.display()))?;
            Config::from_toml(&text).with_context(|| format!("{}", path.display()))?
        }
        None => Config::default(),
    };
    let settings = Settings {
        seed: args.seed,
        cases: args.cases.clone(),
        modes: args.modes.clone(),
        duration_s: args.duration,
        times_s: experiments::thesis::TIMES_S.to_vec(),
        model: Some(load_model(args.model.as_ref())?),
        errors: args.sensor.errors.errors(),
        tremor_scale: args.sensor.tremor,
        config,
    };
    let ex = experiments::run(&settings)?;
    let tables = ex.tables();
    let mut all = String::from(
        "# Chapter 8 regenerated on simulated recordings\n\nWritten by `ins-cli experiments` (docs/experiments.md).\n\n",
    );
    for t in &tables {
        if !args.quiet || t.id == "summary" || t.id == "targets" {
            outln!("{}", t.to_text());
        }
        all.push_str(&t.to_markdown());
        all.push('\n');
    }
    if let Some(dir) = &args.out_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        for t in &tables {
            for (ext, text) in [("csv", t.to_csv()), ("md", t.to_markdown())] {
                let p = dir.join(format!("{}.{ext}", t.id));
                std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))?;
            }
        }
        let p = dir.join("experiments.md");
        std::fs::write(&p, all).with_context(|| format!("cannot write {}", p.display()))?;
        eprintln!("wrote {} tables (CSV and Markdown) and experiments.md to {}", tables.len(), dir.display());
    }
    Ok(ExitCode::SUCCESS)
}
