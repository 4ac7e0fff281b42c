//! `ins-cli train`: train a TDNN motion-state detector from labelled recordings.
//!
//! Labels come from the Arduino button column (`--labels button`: the thesis'
//! method, pressed while walking) or from a truth CSV column paired with each
//! recording (`--labels "Still vicon"`: `NAME_imu.csv` ↔ `NAME_truth.csv`, 1 =
//! still). Every recording is first run through the engine so that the network
//! learns from exactly the calibrated inputs it sees in operation
//! (`Engine::last_detector_input`), then resampled to the model's rate on the
//! scorer's tick grid (`ins_core::tdnn::train::resample_for_training`). The
//! trainer itself is `ins_core::tdnn::train::train`.

use super::EngineArgs;
use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use ins_core::tdnn::train::{Division, Recording, TrainConfig, engine_training_data, train};
use ins_core::tdnn::{Channel, Transfer};
use ins_serial::Format;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `ins-cli train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Labelled recordings (files or folders of `*_imu.csv` + `*_truth.csv`).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Model file to write (`.npz`, docs/model-format.md).
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// Label source: `button` or the name of a truth-CSV column (1 = still).
    #[arg(long, default_value = "button")]
    pub labels: String,
    /// Input channels, comma-separated (docs/model-format.md lists them).
    #[arg(long, default_value = "gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z")]
    pub channels: String,
    /// The network's sample rate, Hz (inputs are resampled to it).
    #[arg(long = "model-rate", value_name = "HZ", default_value_t = 86.0)]
    pub rate: f64,
    /// (`--rate` is a device's line rate in `simulate` and `live`: refused here.)
    #[arg(long = "rate", hide = true, value_name = "HZ")]
    pub old_rate: Option<f64>,
    /// Input delays `A:B` or `A:STEP:B` (inclusive), as MATLAB's `0:40` or `0:2:80`.
    #[arg(long, default_value = "0:40")]
    pub delays: String,
    /// Hidden neurons.
    #[arg(long, default_value_t = 15)]
    pub hidden: usize,
    /// Output transfer function: purelin (thesis 5.2.1) or tansig (5.2.2).
    #[arg(long, default_value = "purelin")]
    pub output_transfer: String,
    /// Data division: random (dividerand), block (divideblock) or recordings.
    #[arg(long, default_value = "random")]
    pub division: String,
    /// With `--division recordings`: validation recordings (names or 0-based indices, comma-separated).
    #[arg(long, default_value = "")]
    pub validation: String,
    /// With `--division recordings`: test recordings (names or indices).
    #[arg(long, default_value = "")]
    pub test: String,
    /// Maximum epochs.
    #[arg(long, default_value_t = 1000)]
    pub epochs: usize,
    /// Consecutive validation failures that stop training.
    #[arg(long, default_value_t = 6)]
    pub max_fail: usize,
    /// Adam step size.
    #[arg(long, default_value_t = 1e-3)]
    pub learning_rate: f64,
    /// Samples per Adam step.
    #[arg(long, default_value_t = 128)]
    pub batch: usize,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Weight of the "moving" samples in the training error relative to the
    /// still ones (1: MATLAB's plain MSE; above 1 penalises false "still").
    #[arg(long, default_value_t = 1.0)]
    pub moving_weight: f64,
    /// Model name stored in the file.
    #[arg(long, default_value = "TDNN")]
    pub name: String,
    /// Training report (JSON).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Engine options used to calibrate the inputs.
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// The JSON training report.
#[derive(Debug, Serialize)]
pub struct Report {
    /// Recordings used, in order.
    pub recordings: Vec<String>,
    /// Model samples per recording.
    pub samples: Vec<usize>,
    /// Epochs run.
    pub epochs: usize,
    /// Epoch kept.
    pub best_epoch: usize,
    /// Why training stopped.
    pub stop: String,
    /// MSE and confusion matrix (rows: target still/moving, columns: output still/moving) per split.
    pub splits: Vec<SplitOut>,
}

/// One split of the report.
#[derive(Debug, Serialize)]
pub struct SplitOut {
    /// `train`, `validation` or `test`.
    pub split: String,
    /// Samples.
    pub samples: usize,
    /// Mean squared error.
    pub mse: f64,
    /// Confusion matrix `[[still→still, still→moving], [moving→still, moving→moving]]`.
    pub confusion: [[u64; 2]; 2],
}

/// `A:B` or MATLAB's `A:S:B` (every `S`-th delay from `A` to `B` inclusive, e.g.
/// `0:2:80`: 41 taps spanning 80 model ticks).
fn parse_delays(s: &str) -> anyhow::Result<Vec<usize>> {
    let parts: Vec<&str> = s.split(':').map(str::trim).collect();
    let num = |p: &str| p.parse::<usize>().with_context(|| format!("--delays {s}: {p:?} is not a number"));
    let (a, step, b) = match parts.as_slice() {
        [a, b] => (num(a)?, 1, num(b)?),
        [a, st, b] => (num(a)?, num(st)?, num(b)?),
        _ => bail!("--delays {s}: expected A:B or A:STEP:B, e.g. 0:40 or 0:2:80"),
    };
    if b < a || b > 1000 || step == 0 {
        bail!("--delays {s}: need A <= B <= 1000 and STEP >= 1");
    }
    Ok((a..=b).step_by(step).collect())
}

struct Labelled {
    name: String,
    inputs: Vec<f64>,
    targets: Vec<f64>,
}

fn files(inputs: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("cannot list {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    let s = f.to_string_lossy();
                    (s.ends_with(".csv") || s.ends_with(".log")) && !s.ends_with("_truth.csv")
                })
                .collect();
            v.sort();
            out.extend(v);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        bail!("no recording to train on");
    }
    Ok(out)
}

fn stem(p: &Path) -> String {
    let s = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    s.strip_suffix("_imu").unwrap_or(&s).to_string()
}

fn labelled(path: &Path, args: &TrainArgs, channels: &[Channel]) -> anyhow::Result<Labelled> {
    let cfg = args.engine.load()?;
    let rec = ins_serial::read_file(path, Format::Auto, &cfg.units)?;
    let name = stem(path);
    let still: Vec<bool> = if args.labels == "button" {
        rec.records
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.sample.button.map(|pressed| !pressed).with_context(|| {
                    format!("{}: line {}: no button column to label from (record {i})", rec.source, r.line)
                })
            })
            .collect::<anyhow::Result<_>>()?
    } else {
        let tp = path.with_file_name(format!("{name}_truth.csv"));
        let truth = ins_serial::truth::read_truth_file(&tp)
            .with_context(|| format!("labels for {} come from {}", rec.source, tp.display()))?;
        let col = truth.column(&args.labels)?;
        let tt = truth.time()?;
        let t: Vec<f64> = rec.samples().map(|s| s.time_s).collect();
        ins_core::eval::labels_at(tt, col, &t)
    };
    let samples: Vec<ins_core::Sample> = rec.samples().copied().collect();
    let (inputs, targets) = engine_training_data(&cfg, &samples, &still, channels, args.rate)?;
    if targets.is_empty() {
        bail!("{}: no sample to train on", rec.source);
    }
    Ok(Labelled { name, inputs, targets })
}

fn pick(list: &str, names: &[String]) -> anyhow::Result<Vec<usize>> {
    list.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| match s.parse::<usize>() {
            Ok(i) if i < names.len() => Ok(i),
            _ => names.iter().position(|n| n == s).with_context(|| format!("no recording named {s:?}")),
        })
        .collect()
}

/// Run the command.
pub fn run(args: TrainArgs) -> anyhow::Result<ExitCode> {
    if let Some(r) = args.old_rate {
        anyhow::bail!(
            "train --rate is now --model-rate {r} (the network's sample rate); --rate is a device's line rate in simulate and live"
        );
    }
    let channels: Vec<Channel> = args
        .channels
        .split(',')
        .map(|c| c.trim().parse::<Channel>().map_err(|e| anyhow::anyhow!("--channels: {e}")))
        .collect::<anyhow::Result<_>>()?;
    let output_transfer = match args.output_transfer.as_str() {
        "purelin" => Transfer::Purelin,
        "tansig" => Transfer::Tansig,
        other => bail!("--output-transfer {other:?}: expected purelin or tansig"),
    };
    let paths = files(&args.inputs)?;
    let data: Vec<Labelled> =
        paths.iter().map(|p| labelled(p, &args, &channels)).collect::<anyhow::Result<_>>()?;
    let names: Vec<String> = data.iter().map(|d| d.name.clone()).collect();
    let division = match args.division.as_str() {
        "random" => Division::Random,
        "block" => Division::Block,
        "recordings" => Division::Recordings {
            validation: pick(&args.validation, &names)?,
            test: pick(&args.test, &names)?,
        },
        other => bail!("--division {other:?}: expected random, block or recordings"),
    };
    let cfg = TrainConfig {
        channels,
        sample_rate_hz: args.rate,
        input_delays: parse_delays(&args.delays)?,
        hidden: args.hidden,
        output_transfer,
        division,
        epochs: args.epochs,
        max_fail: args.max_fail,
        learning_rate: args.learning_rate,
        batch_size: args.batch,
        seed: args.seed,
        moving_weight: args.moving_weight,
        name: args.name.clone(),
        ..TrainConfig::default()
    };
    let recs: Vec<Recording<'_>> =
        data.iter().map(|d| Recording { inputs: &d.inputs, targets: &d.targets }).collect();
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::new(args.epochs as u64)
    } else {
        ProgressBar::hidden()
    };
    if let Ok(style) = ProgressStyle::with_template("train [{bar:30}] epoch {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    let (model, rep) = train(&recs, &cfg, |p| {
        bar.set_position(p.epoch as u64);
        bar.set_message(format!(
            "mse {:.4} val {:.4} fails {}",
            p.train_mse, p.validation_mse, p.validation_fails
        ));
        true
    })?;
    bar.finish_and_clear();
    let file =
        std::fs::File::create(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    model.save_npz(std::io::BufWriter::new(file))?;
    let stop = rep.stop.name();
    let report = Report {
        recordings: names,
        samples: data.iter().map(|d| d.targets.len()).collect(),
        epochs: rep.epochs,
        best_epoch: rep.best_epoch,
        stop: stop.to_string(),
        splits: [("train", rep.train), ("validation", rep.validation), ("test", rep.test)]
            .into_iter()
            .map(|(s, r)| SplitOut {
                split: s.to_string(),
                samples: r.samples,
                mse: r.mse,
                confusion: r.confusion,
            })
            .collect(),
    };
    outln!(
        "trained {} epochs (best {}, stopped by {stop}); wrote {}",
        report.epochs,
        report.best_epoch,
        args.out.display()
    );
    for s in &report.splits {
        let c = s.confusion;
        outln!(
            "  {:<10} {:>7} samples  mse {:.4}  still→still {} still→moving {} moving→still {} moving→moving {}",
            s.split,
            s.samples,
            s.mse,
            c[0][0],
            c[0][1],
            c[1][0],
            c[1][1]
        );
    }
    if let Some(p) = &args.report {
        std::fs::write(p, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::parse_delays;

    #[test]
    fn delays_as_matlab_ranges() {
        assert_eq!(parse_delays("0:3").unwrap(), vec![0, 1, 2, 3]);
        assert_eq!(parse_delays("0:2:7").unwrap(), vec![0, 2, 4, 6]);
        assert_eq!(parse_delays(" 1 : 4 : 9 ").unwrap(), vec![1, 5, 9]);
        for bad in ["4:1", "0:0:4", "0:x", "0", "0:1:2:3", "0:2000"] {
            assert!(parse_delays(bad).is_err(), "{bad}");
        }
    }
}
