//! `ins-cli eval`: accuracy of the engine on recordings with or without truth.
//!
//! Each PATH is a recording or a folder. In a folder, every `*_imu.csv` is paired
//! with its `*_truth.csv` (the layout of `../shared/data/pyshoe_vicon`); other
//! recordings are evaluated alone. With truth: pyshoe's ARMSE-2D/3D (heading
//! aligned where the estimate has travelled 0.8 m), final error, and detector
//! F1 / false-still rate against `--truth-column`. Always: closed-loop error
//! and path length. When a `pyshoe_published_errors.json` lies beside the
//! trials, the published per-trial numbers are printed side by side.
//! The runner is `ins_serial::evaluation` (shared with `ins_py.evaluate`), the
//! metrics those of `ins_core::eval`, which agree with
//! `../shared/tools/ins_eval.py` (tested).

use super::{EngineArgs, load_model};
use crate::outputs::{OutFile, cannot_write, write_file};
use crate::trajectory::TrajectoryWriter;
use anyhow::Context;
use ins_core::eval::TruthAxes;
use ins_core::tdnn::TdnnModel;
use ins_serial::evaluation::{EvalOptions, RecordingResult, Report, Trial, evaluate_trial_with, find_trials};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

/// Arguments of `ins-cli eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Recordings or folders of `*_imu.csv` + `*_truth.csv` pairs.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Truth column holding the still label.
    #[arg(long, default_value = "Still vicon")]
    pub truth_column: String,
    /// Axes of the truth positions: `enu`, `neu` (X north, Y east, Z up), or
    /// `auto`: `neu` for trials beside a `pyshoe_published_errors.json` (the
    /// pyshoe VICON truth is North-East-Up, see `ins_core::eval::TruthAxes`),
    /// `enu` otherwise.
    #[arg(long, value_name = "auto|enu|neu", default_value = "auto", value_parser = parse_axes)]
    pub truth_axes: AxesChoice,
    /// Write the results as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write the per-recording table as CSV.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Evaluate the smoothed trajectory of the stride smoother
    /// (`[eskf.smoother]`, docs/navigation.md) instead of the causal one.
    /// (Recordings with truth always get the smoothed ARMSE-2D in an extra
    /// column, `armse_2d_smoothed_m`, beside the causal figures.)
    #[arg(long)]
    pub smoothed: bool,
    /// Use the truth column COLUMN (still when > 0.5, e.g. `Still vicon`, the
    /// motion capture's zero-velocity labels) as the detector instead of the
    /// configured one: the filter then runs on a reference labelling, which
    /// separates its errors from the detector's (docs/navigation.md).
    /// Where the column is below −0.5 (e.g. −1) the configured detector
    /// decides that sample (an oracle over a span: labels there, the
    /// engine's own decisions and replays elsewhere).
    /// Recordings without that column are an error.
    #[arg(long, value_name = "COLUMN")]
    pub still_from: Option<String>,
    /// Write each evaluated trajectory to DIR/NAME_traj.csv (the format of
    /// `ins-cli replay --out`), e.g. for `../shared/tools/ins_eval.py` or a plot
    /// against the truth. The folder is created.
    #[arg(long, value_name = "DIR")]
    pub trajectories: Option<PathBuf>,
    /// Engine options.
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// `--truth-axes`: given, or chosen per recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxesChoice {
    /// `neu` beside `pyshoe_published_errors.json`, `enu` otherwise.
    Auto,
    /// As given.
    Given(TruthAxes),
}

fn parse_axes(s: &str) -> Result<AxesChoice, String> {
    if s == "auto" { Ok(AxesChoice::Auto) } else { s.parse().map(AxesChoice::Given) }
}

fn options(args: &EvalArgs) -> EvalOptions {
    EvalOptions {
        truth_column: args.truth_column.clone(),
        truth_axes: match args.truth_axes {
            AxesChoice::Auto => None,
            AxesChoice::Given(ax) => Some(ax),
        },
        smoothed: args.smoothed,
        still_from: args.still_from.clone(),
    }
}

/// The configuration of `--config` and the network of `--model`/`ann.model`,
/// read once for all trials.
struct Setup {
    cfg: ins_core::Config,
    model: Option<Arc<TdnnModel>>,
}

/// One trial through `ins_serial::evaluation::evaluate_trial` with the
/// engine of the setup, writing its trajectory with `--trajectories`.
fn evaluate(trial: &Trial, args: &EvalArgs, setup: &Setup) -> anyhow::Result<RecordingResult> {
    let frame = setup.cfg.frame;
    let build = |c| ins_core::tdnn::engine_for(c, setup.model.clone());
    let Some(dir) = &args.trajectories else {
        return Ok(evaluate_trial_with(trial, setup.cfg.clone(), &options(args), build, |_| {})?);
    };
    // the trajectory is written as it comes, row by row
    let path = dir.join(format!("{}_traj.csv", trial.name));
    let mut w = TrajectoryWriter::new(OutFile::create(&path)?, frame).with_context(|| cannot_write(&path))?;
    let mut error = None;
    let result = evaluate_trial_with(trial, setup.cfg.clone(), &options(args), build, |o| {
        if error.is_none()
            && let Err(e) = w.write(o)
        {
            error = Some(e);
        }
    })?;
    if let Some(e) = error {
        return Err(e).with_context(|| cannot_write(&path));
    }
    w.finish().with_context(|| cannot_write(&path))?.finish()?;
    Ok(result)
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.digits$}"))
}

/// Run the command.
pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    let trials = find_trials(&args.paths)?;
    if let Some(dir) = &args.trajectories {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let cfg = args.engine.load()?;
    let setup = Setup { model: load_model(&args.engine, &cfg)?, cfg };
    let mut results = Vec::with_capacity(trials.len());
    for t in &trials {
        let r = evaluate(t, &args, &setup).with_context(|| format!("evaluating {}", t.imu.display()))?;
        if let Some(c) = &r.truth_coverage {
            eprintln!("warning: {}", c.warning(&t.imu.display().to_string()));
        }
        results.push(r);
    }
    let report = Report::new(results);
    let (results, totals) = (&report.results, &report.totals);

    let header = "recording,samples,path_2d_m,loop_2d_m,loop_pct,armse_2d_m,armse_3d_m,final_2d_m,f1,false_still,published_shoe_m,published_best_m,armse_2d_smoothed_m";
    let rows: Vec<String> = results
        .iter()
        .map(|r| {
            let pct = (r.loop_.path_length_2d_m > 0.0)
                .then(|| 100.0 * r.loop_.loop_error_2d_m / r.loop_.path_length_2d_m);
            [
                r.name.clone(),
                r.samples.to_string(),
                format!("{:.2}", r.loop_.path_length_2d_m),
                format!("{:.3}", r.loop_.loop_error_2d_m),
                fmt(pct, 2),
                fmt(r.armse.map(|a| a.armse_2d_m), 3),
                fmt(r.armse.map(|a| a.armse_3d_m), 3),
                fmt(r.armse.map(|a| a.final_error_2d_m), 3),
                fmt(r.detector.map(|d| d.f1), 3),
                fmt(r.detector.map(|d| d.false_still_of_moving), 4),
                fmt(r.published.as_ref().and_then(|p| p.shoe_armse_2d_m), 3),
                fmt(r.published.as_ref().and_then(|p| p.best_armse_2d_m), 3),
                fmt(r.armse_smoothed.map(|a| a.armse_2d_m), 3),
            ]
            .join(",")
        })
        .collect();
    if let Some(path) = &args.csv {
        write_file(path, format!("{header}\n{}\n", rows.join("\n")).as_bytes())?;
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        write_file(path, text.as_bytes())?;
    }
    let widths = [22, 8, 9, 9, 8, 10, 10, 10, 6, 11, 16, 16, 19];
    let line = |cells: Vec<&str>| {
        cells.iter().zip(widths).map(|(c, w)| format!("{c:>w$}")).collect::<Vec<_>>().join(" ")
    };
    outln!("{}", line(header.split(',').collect()));
    for r in &rows {
        outln!("{}", line(r.split(',').collect()));
    }
    outln!(
        "mean over {} recordings: ARMSE-2D {} m, ARMSE-3D {} m, F1 {}, false still {} | published: SHOE {} m, best {} m | smoothed ARMSE-2D {} m",
        totals.recordings,
        fmt(totals.mean_armse_2d_m, 3),
        fmt(totals.mean_armse_3d_m, 3),
        fmt(totals.mean_f1, 3),
        fmt(totals.mean_false_still, 4),
        fmt(totals.mean_published_shoe_m, 3),
        fmt(totals.mean_published_best_m, 3),
        fmt(totals.mean_armse_2d_smoothed_m, 3)
    );
    Ok(ExitCode::SUCCESS)
}
