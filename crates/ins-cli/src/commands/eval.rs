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
//! `../shared/tools/ins_eval.py` (tested). The recordings are evaluated on
//! every core, the results printed in order.
//!
//! `--folds K` adds cross-validation (`ins_core::cv`): every candidate of the
//! search space (`--space`, else the built-in `configs/cv-space.toml`) is
//! evaluated once on every recording, with the same runner; each fold is then
//! scored with the candidate chosen on the other folds, and the
//! cross-validated mean is printed beside the in-sample means.

use super::{EngineArgs, load_model};
use crate::outputs::{OutFile, cannot_write, write_file};
use crate::trajectory::TrajectoryWriter;
use anyhow::Context;
use ins_core::cv::{CvResult, LossTable, Space};
use ins_core::eval::TruthAxes;
use ins_core::tdnn::TdnnModel;
use ins_serial::evaluation::{EvalOptions, RecordingResult, Report, Trial, evaluate_trial_with, find_trials};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The search space of `--folds` without `--space`: `configs/cv-space.toml`.
pub const DEFAULT_SPACE: &str = include_str!("../../../../configs/cv-space.toml");
/// Its name in messages and the JSON.
pub const DEFAULT_SPACE_NAME: &str = "embedded:configs/cv-space.toml";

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
    #[arg(long, value_name = "DIR", conflicts_with = "folds")]
    pub trajectories: Option<PathBuf>,
    /// Cross-validate the search space over the recordings in K folds (K = 5
    /// when only `--folds` is given; 2 <= K <= the number of recordings):
    /// each fold is scored with the candidate of the lowest mean loss over
    /// the other folds (the loss of a recording: ARMSE with truth, else the
    /// closed-loop error; 2D unless the space says `loss = "3d"`). Printed
    /// after the table of the configuration as given: per fold the choice and
    /// its score, the cross-validated mean beside the in-sample means, 2D and
    /// 3D; in the JSON as `cv` (docs/navigation.md, "Cross-validation").
    #[arg(long, value_name = "K", num_args = 0..=1, default_missing_value = "5",
          value_parser = clap::value_parser!(u32).range(2..))]
    pub folds: Option<u32>,
    /// Seed of the fold assignment (recordings sorted by name, a seeded
    /// shuffle, dealt round-robin into the folds; `ins_core::cv`).
    #[arg(long, value_name = "N", default_value_t = ins_core::cv::DEFAULT_FOLD_SEED, requires = "folds")]
    pub fold_seed: u64,
    /// Search space of `--folds` (TOML: named candidates and/or a grid of
    /// dotted configuration keys, applied onto the configuration; format in
    /// docs/navigation.md). Default: the built-in `configs/cv-space.toml`.
    #[arg(long, value_name = "FILE", requires = "folds")]
    pub space: Option<PathBuf>,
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

/// Every trial through [`evaluate`], on every core (the machine's available
/// parallelism, at most one thread a trial); the results in the order of
/// `trials`, the first error by that order.
fn evaluate_all(trials: &[Trial], args: &EvalArgs, setup: &Setup) -> anyhow::Result<Vec<RecordingResult>> {
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, trials.len().max(1));
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<anyhow::Result<RecordingResult>>>> =
        trials.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(t) = trials.get(i) else { break };
                    let r =
                        evaluate(t, args, setup).with_context(|| format!("evaluating {}", t.imu.display()));
                    if let Ok(mut slot) = slots[i].lock() {
                        *slot = Some(r);
                    }
                }
            });
        }
    });
    slots
        .into_iter()
        .zip(trials)
        .map(|(slot, t)| match slot.into_inner() {
            Ok(Some(r)) => r,
            _ => Err(anyhow::anyhow!("evaluating {}: no result", t.imu.display())),
        })
        .collect()
}

/// The loss of a recording in cross-validation, the figure `eval` reports for
/// it: ARMSE-2D/3D with truth, else the closed-loop error 2D/3D.
fn loss_of(r: &RecordingResult) -> [f64; 2] {
    match r.armse {
        Some(a) => [a.armse_2d_m, a.armse_3d_m],
        None => [r.loop_.loop_error_2d_m, r.loop_.loop_error_3d_m],
    }
}

/// What the loss of a recording is: `armse` or `loop`.
fn kind_of(r: &RecordingResult) -> &'static str {
    if r.armse.is_some() { "armse" } else { "loop" }
}

/// `--folds`, checked before anything is evaluated: the folds, the space
/// and every candidate's configuration.
struct CvPlan {
    folds: usize,
    seed: u64,
    assignment: Vec<usize>,
    space_name: String,
    space: Space,
    candidates: Vec<(String, ins_core::Config)>,
}

fn plan_cv(args: &EvalArgs, trials: &[Trial], cfg: &ins_core::Config, k: u32) -> anyhow::Result<CvPlan> {
    let names: Vec<&str> = trials.iter().map(|t| t.name.as_str()).collect();
    let folds = k as usize;
    let assignment = ins_core::cv::assign_folds(&names, folds, args.fold_seed).context("--folds")?;
    let (space_name, text) = match &args.space {
        Some(p) => (
            p.display().to_string(),
            std::fs::read_to_string(p)
                .with_context(|| format!("cannot read search space {}", p.display()))?,
        ),
        None => (DEFAULT_SPACE_NAME.to_string(), DEFAULT_SPACE.to_string()),
    };
    let space = Space::from_toml(&text).with_context(|| space_name.clone())?;
    let candidates = space.configs(cfg).with_context(|| space_name.clone())?;
    Ok(CvPlan { folds, seed: args.fold_seed, assignment, space_name, space, candidates })
}

/// The `cv` object of the JSON.
#[derive(Serialize)]
struct CvJson {
    folds: usize,
    fold_seed: u64,
    space: String,
    loss: ins_core::cv::Loss,
    candidates: Vec<CandidateJson>,
    fold_results: Vec<FoldJson>,
    cv_mean_2d_m: f64,
    cv_mean_3d_m: f64,
    in_sample_default_2d_m: f64,
    in_sample_default_3d_m: f64,
    best_candidate: String,
    in_sample_best_2d_m: f64,
    in_sample_best_3d_m: f64,
    held_out: Vec<HeldOutJson>,
}

#[derive(Serialize)]
struct CandidateJson {
    name: String,
    set: toml::Table,
    in_sample_2d_m: f64,
    in_sample_3d_m: f64,
}

#[derive(Serialize)]
struct FoldJson {
    fold: usize,
    recordings: Vec<String>,
    chosen: String,
    training_loss_m: f64,
    score_2d_m: f64,
    score_3d_m: f64,
}

#[derive(Serialize)]
struct HeldOutJson {
    recording: String,
    kind: &'static str,
    fold: usize,
    chosen: String,
    loss_2d_m: f64,
    loss_3d_m: f64,
}

/// The JSON of `eval --json`: the report of the configuration as given, and
/// with `--folds` the cross-validation.
#[derive(Serialize)]
struct EvalJson<'a> {
    #[serde(flatten)]
    report: &'a Report,
    #[serde(skip_serializing_if = "Option::is_none")]
    cv: Option<CvJson>,
}

/// Evaluate every candidate but the base (whose results are `base`) on every
/// trial, and cross-validate.
fn cross_validate(
    plan: &CvPlan,
    trials: &[Trial],
    args: &EvalArgs,
    base: &[RecordingResult],
) -> anyhow::Result<(LossTable, CvResult)> {
    let n = plan.candidates.len();
    let mut loss = vec![base.iter().map(loss_of).collect::<Vec<_>>()];
    for (i, (name, cfg)) in plan.candidates.iter().enumerate().skip(1) {
        let start = Instant::now();
        let setup = Setup { model: load_model(&args.engine, cfg)?, cfg: cfg.clone() };
        let results = evaluate_all(trials, args, &setup).with_context(|| format!("candidate `{name}`"))?;
        let row: Vec<[f64; 2]> = results.iter().map(loss_of).collect();
        let m = |j: usize| row.iter().map(|l| l[j]).sum::<f64>() / row.len() as f64;
        eprintln!(
            "cross-validation: candidate {}/{n} `{name}`: mean loss 2D {:.4} m, 3D {:.4} m ({:.1} s)",
            i + 1,
            m(0),
            m(1),
            start.elapsed().as_secs_f64()
        );
        loss.push(row);
    }
    let table = LossTable {
        candidates: plan.candidates.iter().map(|(n, _)| n.clone()).collect(),
        recordings: trials.iter().map(|t| t.name.clone()).collect(),
        loss,
    };
    let result = ins_core::cv::cross_validate(&table, &plan.assignment, plan.space.loss)?;
    Ok((table, result))
}

fn cv_json(plan: &CvPlan, table: &LossTable, r: &CvResult, base: &[RecordingResult]) -> CvJson {
    let name = |c: usize| table.candidates[c].clone();
    let set = |c: usize| -> toml::Table {
        match c.checked_sub(1).and_then(|i| plan.space.candidates.get(i)) {
            Some(cand) => cand.set.iter().cloned().collect(),
            None => toml::Table::new(),
        }
    };
    let fold_of: Vec<usize> = plan.assignment.clone();
    CvJson {
        folds: plan.folds,
        fold_seed: plan.seed,
        space: plan.space_name.clone(),
        loss: r.loss,
        candidates: (0..table.candidates.len())
            .map(|c| CandidateJson {
                name: name(c),
                set: set(c),
                in_sample_2d_m: r.in_sample[c][0],
                in_sample_3d_m: r.in_sample[c][1],
            })
            .collect(),
        fold_results: r
            .fold_results
            .iter()
            .enumerate()
            .map(|(f, fr)| FoldJson {
                fold: f + 1,
                recordings: fr.recordings.iter().map(|&i| table.recordings[i].clone()).collect(),
                chosen: name(fr.chosen),
                training_loss_m: fr.training_loss,
                score_2d_m: fr.score[0],
                score_3d_m: fr.score[1],
            })
            .collect(),
        cv_mean_2d_m: r.cv_mean[0],
        cv_mean_3d_m: r.cv_mean[1],
        in_sample_default_2d_m: r.in_sample[0][0],
        in_sample_default_3d_m: r.in_sample[0][1],
        best_candidate: name(r.best_in_sample),
        in_sample_best_2d_m: r.in_sample[r.best_in_sample][0],
        in_sample_best_3d_m: r.in_sample[r.best_in_sample][1],
        held_out: (0..table.recordings.len())
            .map(|i| HeldOutJson {
                recording: table.recordings[i].clone(),
                kind: kind_of(&base[i]),
                fold: fold_of[i] + 1,
                chosen: name(r.fold_results[fold_of[i]].chosen),
                loss_2d_m: r.held_out[i][0],
                loss_3d_m: r.held_out[i][1],
            })
            .collect(),
    }
}

/// The cross-validation's lines of the printed output.
fn print_cv(plan: &CvPlan, table: &LossTable, r: &CvResult, base: &[RecordingResult]) {
    let f4 = |x: f64| format!("{x:.4}");
    let w = table.candidates.iter().map(|c| c.len()).max().unwrap_or(0).max(9);
    outln!();
    outln!(
        "cross-validation: {} folds of {} recordings (fold seed {}), {} candidates ({}), chosen on the {} loss",
        plan.folds,
        table.recordings.len(),
        plan.seed,
        table.candidates.len(),
        plan.space_name,
        match r.loss {
            ins_core::cv::Loss::TwoD => "2D",
            ins_core::cv::Loss::ThreeD => "3D",
        }
    );
    outln!("{:<w$} {:>13} {:>13}", "candidate", "in-sample 2D", "in-sample 3D");
    for (c, m) in table.candidates.iter().zip(&r.in_sample) {
        outln!("{c:<w$} {:>13} {:>13}", f4(m[0]), f4(m[1]));
    }
    outln!(
        "{:>4} {:>10} {:<w$} {:>11} {:>9} {:>9}",
        "fold",
        "recordings",
        "chosen",
        "training",
        "score 2D",
        "score 3D"
    );
    for (f, fr) in r.fold_results.iter().enumerate() {
        outln!(
            "{:>4} {:>10} {:<w$} {:>11} {:>9} {:>9}",
            f + 1,
            fr.recordings.len(),
            table.candidates[fr.chosen],
            f4(fr.training_loss),
            f4(fr.score[0]),
            f4(fr.score[1])
        );
    }
    let best = r.best_in_sample;
    outln!("cross-validated mean: 2D {} m, 3D {} m", f4(r.cv_mean[0]), f4(r.cv_mean[1]));
    outln!("in-sample mean (default): 2D {} m, 3D {} m", f4(r.in_sample[0][0]), f4(r.in_sample[0][1]));
    outln!(
        "in-sample mean (best candidate, `{}`): 2D {} m, 3D {} m",
        table.candidates[best],
        f4(r.in_sample[best][0]),
        f4(r.in_sample[best][1])
    );
    // with both kinds of recording, each kind's held-out figures beside its in-sample ones
    let armse: Vec<usize> = (0..base.len()).filter(|&i| base[i].armse.is_some()).collect();
    if armse.len() < base.len() {
        let mean =
            |rows: &[[f64; 2]], j: usize| armse.iter().map(|&i| rows[i][j]).sum::<f64>() / armse.len() as f64;
        if !armse.is_empty() {
            outln!(
                "  recordings with truth ({}): ARMSE-2D {} m, ARMSE-3D {} m held out; default {} / {} m",
                armse.len(),
                f4(mean(&r.held_out, 0)),
                f4(mean(&r.held_out, 1)),
                f4(mean(&table.loss[0], 0)),
                f4(mean(&table.loss[0], 1))
            );
        }
        for (i, b) in base.iter().enumerate().filter(|(_, b)| b.armse.is_none()) {
            outln!(
                "  {} (closed loop): 2D {} m, 3D {} m held out (`{}`); default {} / {} m",
                b.name,
                f4(r.held_out[i][0]),
                f4(r.held_out[i][1]),
                table.candidates[r.fold_results[plan.assignment[i]].chosen],
                f4(table.loss[0][i][0]),
                f4(table.loss[0][i][1])
            );
        }
    }
}

/// Run the command.
pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    let trials = find_trials(&args.paths)?;
    if let Some(dir) = &args.trajectories {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let cfg = args.engine.load()?;
    let plan = args.folds.map(|k| plan_cv(&args, &trials, &cfg, k)).transpose()?;
    let setup = Setup { model: load_model(&args.engine, &cfg)?, cfg };
    let results = evaluate_all(&trials, &args, &setup)?;
    for (r, t) in results.iter().zip(&trials) {
        if let Some(c) = &r.truth_coverage {
            eprintln!("warning: {}", c.warning(&t.imu.display().to_string()));
        }
    }
    let cv = match &plan {
        Some(p) => Some(cross_validate(p, &trials, &args, &results)?),
        None => None,
    };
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
        let cv = plan.as_ref().zip(cv.as_ref()).map(|(p, (t, r))| cv_json(p, t, r, results));
        let text = serde_json::to_string_pretty(&EvalJson { report: &report, cv })?;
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
    if let (Some(p), Some((t, r))) = (&plan, &cv) {
        print_cv(p, t, r, results);
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_space_applies_to_the_default_configuration() {
        let space = Space::from_toml(DEFAULT_SPACE).unwrap();
        let cfgs = space.configs(&ins_core::Config::default()).unwrap();
        assert!(cfgs.len() <= 12, "{} candidates", cfgs.len());
        // every candidate changes the configuration, and no two are the same
        for (i, (n, c)) in cfgs.iter().enumerate() {
            for (m, d) in &cfgs[..i] {
                assert_ne!(c, d, "`{n}` and `{m}`");
            }
        }
    }
}
