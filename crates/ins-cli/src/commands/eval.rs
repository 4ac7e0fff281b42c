//! `ins-cli eval`: accuracy of the engine on recordings with or without truth.
//!
//! Each PATH is a recording or a folder. In a folder, every `*_imu.csv` is paired
//! with its `*_truth.csv` (the layout of `../shared/data/pyshoe_vicon`); other
//! recordings are evaluated alone. With truth: pyshoe's ARMSE-2D/3D (heading
//! aligned where the estimate has travelled 0.8 m), final error, and detector
//! F1 / false-still rate against `--truth-column`. Always: closed-loop error
//! and path length. When a `pyshoe_published_errors.json` lies beside the
//! trials, the published per-trial numbers are printed side by side.
//! The metrics are those of `ins_core::eval`, which agree with
//! `../shared/tools/ins_eval.py` (tested).

use super::{EngineArgs, build_engine};
use anyhow::Context;
use ins_core::eval::{
    ArmseMetrics, DetectorMetrics, LoopMetrics, TruthAxes, armse, detector_metrics, loop_metrics,
    truth_to_enu,
};
use ins_serial::Format;
use nalgebra::Vector3;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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

/// Published pyshoe numbers for one trial.
#[derive(Debug, Clone, Serialize)]
pub struct Published {
    /// ARMSE-2D of pyshoe's EKF with the SHOE detector tuned for the trial, m.
    pub shoe_armse_2d_m: Option<f64>,
    /// The best of the published detectors for the trial, m.
    pub best_armse_2d_m: Option<f64>,
    /// Which detector that was.
    pub best_detector: Option<String>,
}

/// Results for one recording.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingResult {
    /// Name (file stem without `_imu`).
    pub name: String,
    /// Samples evaluated.
    pub samples: usize,
    /// Closed-loop figures.
    pub loop_: LoopMetrics,
    /// ARMSE against truth, when there is truth.
    pub armse: Option<ArmseMetrics>,
    /// ARMSE of the stride smoother's trajectory (`[eskf.smoother]`), when
    /// there is truth: the same run, so the causal figures are unchanged.
    pub armse_smoothed: Option<ArmseMetrics>,
    /// Detector agreement, when the truth has the label column.
    pub detector: Option<DetectorMetrics>,
    /// Axes the truth positions were read in, when there is truth.
    pub truth_axes: Option<TruthAxes>,
    /// Published numbers, when known.
    pub published: Option<Published>,
}

/// Means over the recordings that have each figure.
#[derive(Debug, Clone, Serialize)]
pub struct Totals {
    /// Recordings evaluated.
    pub recordings: usize,
    /// Mean ARMSE-2D, m.
    pub mean_armse_2d_m: Option<f64>,
    /// Mean ARMSE-3D, m.
    pub mean_armse_3d_m: Option<f64>,
    /// Mean ARMSE-2D of the smoothed trajectories, m.
    pub mean_armse_2d_smoothed_m: Option<f64>,
    /// Mean detector F1.
    pub mean_f1: Option<f64>,
    /// Mean false-still rate.
    pub mean_false_still: Option<f64>,
    /// Mean published SHOE ARMSE-2D over the same recordings, m.
    pub mean_published_shoe_m: Option<f64>,
    /// Mean published best-of-detectors ARMSE-2D, m.
    pub mean_published_best_m: Option<f64>,
}

struct Job {
    name: String,
    imu: PathBuf,
    truth: Option<PathBuf>,
    published: Option<PathBuf>,
}

fn jobs(paths: &[PathBuf]) -> anyhow::Result<Vec<Job>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("cannot list {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "csv" || x == "log"))
                .filter(|f| !f.to_string_lossy().ends_with("_truth.csv"))
                .collect();
            files.sort();
            if files.is_empty() {
                anyhow::bail!("{}: no recording found", p.display());
            }
            for f in files {
                out.push(job(&f));
            }
        } else {
            out.push(job(p));
        }
    }
    Ok(out)
}

fn job(imu: &Path) -> Job {
    let stem = imu.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name = stem.strip_suffix("_imu").unwrap_or(&stem).to_string();
    let dir = imu.parent().unwrap_or(Path::new("."));
    let truth = dir.join(format!("{name}_truth.csv"));
    let published = dir.join("pyshoe_published_errors.json");
    Job {
        name,
        imu: imu.to_path_buf(),
        truth: truth.is_file().then_some(truth),
        published: published.is_file().then_some(published),
    }
}

fn published_for(file: &Path, name: &str) -> anyhow::Result<Option<Published>> {
    let text = std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("{}", file.display()))?;
    Ok(v.get(name).map(|t| Published {
        shoe_armse_2d_m: t["pyshoe_armse2d_tuned"]["shoe"].as_f64(),
        best_armse_2d_m: t["pyshoe_best_armse2d"].as_f64(),
        best_detector: t["pyshoe_best_detector"].as_str().map(str::to_string),
    }))
}

fn evaluate(job: &Job, args: &EvalArgs) -> anyhow::Result<RecordingResult> {
    let mut cfg = args.engine.load()?;
    // With truth the smoother always runs: its ARMSE goes in an extra column
    // (the causal output is the same with it on, tested bit for bit).
    let smoother = args.smoothed || job.truth.is_some();
    if smoother {
        cfg.eskf.smoother.enabled = true;
    }
    let rec = ins_serial::read_file(&job.imu, Format::Auto, &cfg.units)?;
    let truth = match &job.truth {
        Some(tp) => Some(ins_serial::truth::read_truth_file(tp)?),
        None => None,
    };
    let labels: Vec<Option<bool>> = match &args.still_from {
        Some(col) => {
            let truth = truth.as_ref().with_context(|| {
                format!("--still-from {col:?}: {} has no truth file beside it", job.imu.display())
            })?;
            let times: Vec<f64> = rec.samples().map(|s| s.time_s).collect();
            ins_core::eval::labels_at(truth.time()?, truth.column(col)?, &times)
                .into_iter()
                .map(Some)
                .collect()
        }
        None => vec![None; rec.samples().len()],
    };
    let frame = cfg.frame;
    let mut engine = build_engine(&args.engine, cfg)?;
    let input = rec.samples().zip(labels.iter().copied());
    let (outputs, smoothed) = if smoother {
        let (causal, smoothed) = ins_core::engine::run_all_smoothed_with_still(&mut engine, input);
        if args.smoothed { (smoothed, None) } else { (causal, Some(smoothed)) }
    } else {
        (ins_core::engine::run_all_with_still(&mut engine, input), None)
    };
    if let Some(dir) = &args.trajectories {
        let path = dir.join(format!("{}_traj.csv", job.name));
        let write = || -> std::io::Result<()> {
            let f = std::io::BufWriter::new(std::fs::File::create(&path)?);
            let mut w = crate::trajectory::TrajectoryWriter::new(f, frame)?;
            for o in &outputs {
                w.write(o)?;
            }
            w.finish().map(drop)
        };
        write().with_context(|| format!("cannot write {}", path.display()))?;
    }
    let t: Vec<f64> = outputs.iter().map(|o| o.time_s).collect();
    let p: Vec<Vector3<f64>> = outputs.iter().map(|o| o.position_m).collect();
    let still: Vec<bool> = outputs.iter().map(|o| o.still).collect();
    let (mut a, mut a_smoothed, mut d, mut axes) = (None, None, None, None);
    if let Some(truth) = &truth {
        let gt_t = truth.time()?;
        let gt_p: Vec<Vector3<f64>> = truth.positions()?.into_iter().map(Vector3::from).collect();
        let ax = match args.truth_axes {
            AxesChoice::Given(ax) => ax,
            AxesChoice::Auto if job.published.is_some() => TruthAxes::Neu,
            AxesChoice::Auto => TruthAxes::Enu,
        };
        axes = Some(ax);
        let gt_enu = truth_to_enu(&gt_p, ax);
        a = armse(&t, &p, gt_t, &gt_enu);
        a_smoothed = match &smoothed {
            Some(sm) => {
                let ts: Vec<f64> = sm.iter().map(|o| o.time_s).collect();
                let ps: Vec<Vector3<f64>> = sm.iter().map(|o| o.position_m).collect();
                armse(&ts, &ps, gt_t, &gt_enu)
            }
            // `--smoothed`: the main figures are the smoothed ones
            None if args.smoothed => a,
            None => None,
        };
        if let Ok(label) = truth.column(&args.truth_column) {
            d = Some(detector_metrics(&t, &still, gt_t, label));
        }
    }
    let published = match &job.published {
        Some(f) => published_for(f, &job.name)?,
        None => None,
    };
    Ok(RecordingResult {
        name: job.name.clone(),
        samples: outputs.len(),
        loop_: loop_metrics(&p),
        armse: a,
        armse_smoothed: a_smoothed,
        detector: d,
        truth_axes: axes,
        published,
    })
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.digits$}"))
}

/// Run the command.
pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    let jobs = jobs(&args.paths)?;
    if let Some(dir) = &args.trajectories {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut results = Vec::with_capacity(jobs.len());
    for j in &jobs {
        results.push(evaluate(j, &args).with_context(|| format!("evaluating {}", j.imu.display()))?);
    }
    let totals = Totals {
        recordings: results.len(),
        mean_armse_2d_m: mean(results.iter().filter_map(|r| r.armse.map(|a| a.armse_2d_m))),
        mean_armse_3d_m: mean(results.iter().filter_map(|r| r.armse.map(|a| a.armse_3d_m))),
        mean_armse_2d_smoothed_m: mean(results.iter().filter_map(|r| r.armse_smoothed.map(|a| a.armse_2d_m))),
        mean_f1: mean(results.iter().filter_map(|r| r.detector.map(|d| d.f1))),
        mean_false_still: mean(results.iter().filter_map(|r| r.detector.map(|d| d.false_still_of_moving))),
        mean_published_shoe_m: mean(results.iter().filter_map(|r| r.published.as_ref()?.shoe_armse_2d_m)),
        mean_published_best_m: mean(results.iter().filter_map(|r| r.published.as_ref()?.best_armse_2d_m)),
    };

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
        std::fs::write(path, format!("{header}\n{}\n", rows.join("\n")))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(path) = &args.json {
        #[derive(Serialize)]
        struct All<'a> {
            results: &'a [RecordingResult],
            totals: &'a Totals,
        }
        let text = serde_json::to_string_pretty(&All { results: &results, totals: &totals })?;
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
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
