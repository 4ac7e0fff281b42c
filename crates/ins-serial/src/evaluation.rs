//! Accuracy of the engine on recordings with or without truth: the runner
//! behind `ins-cli eval` and `ins_py.evaluate`, so that both report the same
//! numbers from the same code.
//!
//! A *trial* is a recording (`*_imu.csv` or any file [`crate::read_file`]
//! reads) with, when it lies beside it, a `NAME_truth.csv`
//! ([`crate::truth`]: time, positions, still labels) and a
//! `pyshoe_published_errors.json` (the published per-trial figures of the
//! pyshoe VICON trials). [`find_trials`] pairs the files of folders and lists;
//! [`evaluate_trial`] runs a fresh engine over one trial and computes the
//! metrics of [`ins_core::eval`] (pyshoe's ARMSE, closed-loop error, detector
//! agreement), which agree with `../shared/tools/ins_eval.py` (tested in
//! `ins-cli`); [`Totals::of`] averages them. The JSON of `ins-cli eval --json`
//! is [`Report`] serialised.

use crate::error::ReadError;
use crate::format::Format;
use crate::truth::TruthError;
use ins_core::eval::{
    ArmseFirstPass, ArmseMetrics, DetectorAccumulator, DetectorMetrics, Interp, LoopAccumulator, LoopMetrics,
    TruthAxes,
};
use ins_core::{Config, Engine, Output};
use nalgebra::Vector3;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The file of published per-trial figures beside the pyshoe trials; its
/// presence also makes `truth_axes` "auto" read the truth as North-East-Up.
pub const PUBLISHED_FILE: &str = "pyshoe_published_errors.json";

/// Error of an evaluation; every variant names the file it concerns.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A folder could not be listed.
    #[error("cannot list {dir}: {error}")]
    List {
        /// The folder.
        dir: String,
        /// The I/O error.
        #[source]
        error: std::io::Error,
    },
    /// A folder holds no recording.
    #[error("{dir}: no recording found (expected *_imu.csv, *.csv or *.log files)")]
    NoRecording {
        /// The folder.
        dir: String,
    },
    /// The recording could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The truth could not be read or lacks a column.
    #[error(transparent)]
    Truth(#[from] TruthError),
    /// `still_from` names a truth column, but the recording has no truth.
    #[error("still_from {column:?}: {imu} has no truth file beside it")]
    NoTruthForLabels {
        /// The recording.
        imu: String,
        /// The column asked for.
        column: String,
    },
    /// The published figures could not be read.
    #[error("{file}: {reason}")]
    Published {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// The temporary file that holds a trajectory while it is evaluated
    /// failed.
    #[error("{imu}: cannot keep the trajectory in a temporary file: {error}")]
    Spill {
        /// The recording.
        imu: String,
        /// The I/O error.
        #[source]
        error: std::io::Error,
    },
    /// The engine could not be built for the configuration (e.g. an `ann`
    /// mode without a model).
    #[error("{imu}: {reason}")]
    Engine {
        /// The recording.
        imu: String,
        /// The builder's message.
        reason: String,
    },
}

/// One recording and what lies beside it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Trial {
    /// File stem without `_imu`.
    pub name: String,
    /// The recording.
    pub imu: PathBuf,
    /// `NAME_truth.csv` beside it, when present.
    pub truth: Option<PathBuf>,
    /// `pyshoe_published_errors.json` beside it, when present.
    pub published: Option<PathBuf>,
}

impl Trial {
    /// The trial of one recording file, with the truth and published figures
    /// found beside it.
    pub fn of(imu: &Path) -> Trial {
        let stem = imu.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let name = stem.strip_suffix("_imu").unwrap_or(&stem).to_string();
        let dir = imu.parent().unwrap_or(Path::new("."));
        let truth = dir.join(format!("{name}_truth.csv"));
        let published = dir.join(PUBLISHED_FILE);
        Trial {
            name,
            imu: imu.to_path_buf(),
            truth: truth.is_file().then_some(truth),
            published: published.is_file().then_some(published),
        }
    }
}

/// The trials of `paths`: a file is one trial; a folder gives every `*.csv`
/// and `*.log` in it except the `*_truth.csv`, in name order.
pub fn find_trials<P: AsRef<Path>>(paths: &[P]) -> Result<Vec<Trial>, EvalError> {
    let mut out = Vec::new();
    for p in paths {
        let p = p.as_ref();
        if p.is_dir() {
            let dir = p.display().to_string();
            let entries =
                std::fs::read_dir(p).map_err(|error| EvalError::List { dir: dir.clone(), error })?;
            let mut files: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "csv" || x == "log"))
                .filter(|f| !f.to_string_lossy().ends_with("_truth.csv"))
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(EvalError::NoRecording { dir });
            }
            out.extend(files.iter().map(|f| Trial::of(f)));
        } else {
            out.push(Trial::of(p));
        }
    }
    Ok(out)
}

/// How to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalOptions {
    /// Truth column holding the still label the detector is scored against.
    pub truth_column: String,
    /// Axes of the truth positions; `None`: North-East-Up for trials beside
    /// [`PUBLISHED_FILE`] (the pyshoe VICON truth, see [`TruthAxes`]),
    /// East-North-Up otherwise.
    pub truth_axes: Option<TruthAxes>,
    /// Evaluate the stride smoother's trajectory instead of the causal one.
    pub smoothed: bool,
    /// Drive the filter with this truth column (still when > 0.5) instead of
    /// the configured detector; where it is below −0.5 the detector decides
    /// (an oracle over a span).
    pub still_from: Option<String>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            truth_column: "Still vicon".into(),
            truth_axes: None,
            smoothed: false,
            still_from: None,
        }
    }
}

/// Published pyshoe numbers for one trial.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Published {
    /// ARMSE-2D of pyshoe's EKF with the SHOE detector tuned for the trial, m.
    pub shoe_armse_2d_m: Option<f64>,
    /// The best of the published detectors for the trial, m.
    pub best_armse_2d_m: Option<f64>,
    /// Which detector that was.
    pub best_detector: Option<String>,
}

/// Results for one recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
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
    /// Present only when the truth does not cover the recording: the span
    /// the truth covers, on which alone ARMSE and detector figures were
    /// scored (the closed-loop figures stay those of the whole recording).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_coverage: Option<TruthCoverage>,
}

/// Where the truth covers only part of a recording ([`RecordingResult::truth_coverage`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TruthCoverage {
    /// First and last time of the recording's outputs, s.
    pub recording_s: [f64; 2],
    /// First and last time of the truth, s.
    pub truth_s: [f64; 2],
    /// Share of the recording's time span the truth covers, 0–1.
    pub covered_fraction: f64,
    /// Outputs inside the truth's span (those scored against it).
    pub scored_samples: usize,
}

impl TruthCoverage {
    /// A warning for the user: what was scored.
    pub fn warning(&self, name: &str) -> String {
        format!(
            "{name}: the truth covers {:.1}–{:.1} s of the recording's {:.1}–{:.1} s ({:.0} %): \
             ARMSE and detector figures score only those {} samples",
            self.truth_s[0],
            self.truth_s[1],
            self.recording_s[0],
            self.recording_s[1],
            100.0 * self.covered_fraction,
            self.scored_samples
        )
    }
}

/// A truth that starts later or ends earlier than the recording by more
/// than this, seconds (or one truth sample), does not cover it.
pub const TRUTH_COVER_TOLERANCE_S: f64 = 0.1;

/// Where the truth (`truth`, scanned) does not cover the outputs' time span
/// `t0..=t1`: the coverage, with `in_span` outputs inside the truth's span.
fn coverage(t0: f64, t1: f64, truth: &TruthFile, in_span: usize) -> Option<TruthCoverage> {
    let (g0, g1) = truth.span?;
    let step = if truth.rows > 1 { (g1 - g0) / (truth.rows - 1) as f64 } else { 0.0 };
    let tol = TRUTH_COVER_TOLERANCE_S.max(step);
    if g0 <= t0 + tol && g1 >= t1 - tol {
        return None;
    }
    let span = t1 - t0;
    let covered = (g1.min(t1) - g0.max(t0)).max(0.0);
    Some(TruthCoverage {
        recording_s: [t0, t1],
        truth_s: [g0, g1],
        covered_fraction: if span > 0.0 { covered / span } else { 0.0 },
        scored_samples: in_span,
    })
}

/// Means over the recordings that have each figure.
#[derive(Debug, Clone, PartialEq, Serialize)]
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

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

impl Totals {
    /// The means of `results`.
    pub fn of(results: &[RecordingResult]) -> Totals {
        Totals {
            recordings: results.len(),
            mean_armse_2d_m: mean(results.iter().filter_map(|r| r.armse.map(|a| a.armse_2d_m))),
            mean_armse_3d_m: mean(results.iter().filter_map(|r| r.armse.map(|a| a.armse_3d_m))),
            mean_armse_2d_smoothed_m: mean(
                results.iter().filter_map(|r| r.armse_smoothed.map(|a| a.armse_2d_m)),
            ),
            mean_f1: mean(results.iter().filter_map(|r| r.detector.map(|d| d.f1))),
            mean_false_still: mean(
                results.iter().filter_map(|r| r.detector.map(|d| d.false_still_of_moving)),
            ),
            mean_published_shoe_m: mean(results.iter().filter_map(|r| r.published.as_ref()?.shoe_armse_2d_m)),
            mean_published_best_m: mean(results.iter().filter_map(|r| r.published.as_ref()?.best_armse_2d_m)),
        }
    }
}

/// Every recording's results and their means: the JSON of `ins-cli eval --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Per recording, in the order evaluated.
    pub results: Vec<RecordingResult>,
    /// The means.
    pub totals: Totals,
}

impl Report {
    /// The report of `results`.
    pub fn new(results: Vec<RecordingResult>) -> Report {
        let totals = Totals::of(&results);
        Report { results, totals }
    }
}

/// The published figures of trial `name` in `file`, `None` when it lists no
/// such trial.
pub fn published_for(file: &Path, name: &str) -> Result<Option<Published>, EvalError> {
    let err = |reason: String| EvalError::Published { file: file.display().to_string(), reason };
    let text = std::fs::read_to_string(file).map_err(|e| err(e.to_string()))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
    Ok(v.get(name).map(|t| Published {
        shoe_armse_2d_m: t["pyshoe_armse2d_tuned"]["shoe"].as_f64(),
        best_armse_2d_m: t["pyshoe_best_armse2d"].as_f64(),
        best_detector: t["pyshoe_best_detector"].as_str().map(str::to_string),
    }))
}

/// One evaluated trial: its figures and the trajectory they were computed on
/// (the smoothed one with [`EvalOptions::smoothed`], the causal one otherwise).
#[derive(Debug, Clone)]
pub struct Evaluated {
    /// The figures.
    pub result: RecordingResult,
    /// The evaluated trajectory.
    pub outputs: Vec<Output>,
}

/// [`evaluate_trial_with`], keeping the evaluated trajectory in memory (for
/// tests and short recordings).
pub fn evaluate_trial<E: std::fmt::Display>(
    trial: &Trial,
    cfg: Config,
    opts: &EvalOptions,
    build: impl FnOnce(Config) -> Result<Engine, E>,
) -> Result<Evaluated, EvalError> {
    let mut outputs = Vec::new();
    let result = evaluate_trial_with(trial, cfg, opts, build, |o| outputs.push(*o))?;
    Ok(Evaluated { result, outputs })
}

/// Run a fresh engine over `trial` and compute its figures; `on_output` sees
/// every output of the evaluated trajectory (the smoothed one with
/// [`EvalOptions::smoothed`], the causal one otherwise) as it comes. `cfg` is
/// the configuration; `build` makes the engine from it (the callers add the
/// network model of the `ann` modes). With truth the stride smoother always
/// runs, for the smoothed ARMSE beside the causal one (the causal output is
/// the same with it on, tested bit for bit in `ins-core`).
///
/// The recording and the truth stream through in constant memory: the
/// engine's outputs are spilled to an anonymous temporary file (33 bytes per
/// output and trajectory, only with truth), and the metrics are accumulated
/// over that file and the truth read again ([`ins_core::eval::ArmseFirstPass`]
/// and its second pass, [`ins_core::eval::Interp`]), with the same figures,
/// bit for bit, as the slice functions of [`ins_core::eval`].
pub fn evaluate_trial_with<E: std::fmt::Display>(
    trial: &Trial,
    mut cfg: Config,
    opts: &EvalOptions,
    build: impl FnOnce(Config) -> Result<Engine, E>,
    mut on_output: impl FnMut(&Output),
) -> Result<RecordingResult, EvalError> {
    let smoother = opts.smoothed || trial.truth.is_some();
    if smoother {
        cfg.eskf.smoother.enabled = true;
    }
    let stream = crate::open_file(&trial.imu, Format::Auto, &cfg.units)?;
    let truth = trial.truth.as_deref().map(|p| TruthFile::scan(p, opts)).transpose()?;
    let mut labels = match &opts.still_from {
        Some(col) => {
            let truth = truth.as_ref().ok_or_else(|| EvalError::NoTruthForLabels {
                imu: trial.imu.display().to_string(),
                column: col.clone(),
            })?;
            let index = truth.still_from.ok_or_else(|| truth.missing(col))?;
            Some(Interp::new(truth.rows(truth.time, [index])?))
        }
        None => None,
    };
    let mut engine = build(cfg)
        .map_err(|e| EvalError::Engine { imu: trial.imu.display().to_string(), reason: e.to_string() })?;
    let spill_err = |e| spill_error(trial, e);
    let mut tracks = Tracks {
        on_output: &mut on_output,
        smoothed: opts.smoothed,
        loop_acc: LoopAccumulator::default(),
        samples: 0,
        // with truth: the evaluated trajectory and, beside the causal one,
        // the smoothed
        spill_e: truth.as_ref().map(|_| Spill::new()).transpose().map_err(spill_err)?,
        spill_s: truth
            .as_ref()
            .filter(|_| !opts.smoothed)
            .map(|_| Spill::new())
            .transpose()
            .map_err(spill_err)?,
        truth_span: truth.as_ref().and_then(|t| t.span),
        t_range: None,
        in_span: 0,
    };
    for r in stream {
        let r = r?;
        let still = match labels.as_mut() {
            Some(l) => {
                let v = l.at(r.sample.time_s).map_or(f64::NAN, |[v]| v);
                if v < -0.5 { None } else { Some(v > 0.5) }
            }
            None => None,
        };
        if let Some(o) = engine.step_with_still(&r.sample, still) {
            tracks.causal(&o).map_err(spill_err)?;
        }
        while let Some(o) = engine.pop_smoothed() {
            tracks.smoothed(&o).map_err(spill_err)?;
        }
    }
    while let Some(o) = engine.finish() {
        tracks.causal(&o).map_err(spill_err)?;
        while let Some(o) = engine.pop_smoothed() {
            tracks.smoothed(&o).map_err(spill_err)?;
        }
    }
    while let Some(o) = engine.pop_smoothed() {
        tracks.smoothed(&o).map_err(spill_err)?;
    }
    if let Some(l) = labels {
        l.source().check()?;
    }
    let Tracks { loop_acc, samples, spill_e, spill_s, t_range, in_span, .. } = tracks;
    // a truth that covers only part of the recording scores that part (the
    // truth's samples are the scored ones), and says so
    let truth_coverage = match (&truth, t_range) {
        (Some(truth), Some((t0, t1))) => coverage(t0, t1, truth, in_span),
        _ => None,
    };
    let (mut a, mut a_smoothed, mut d, mut axes) = (None, None, None, None);
    if let (Some(truth), Some(spill_e)) = (&truth, spill_e) {
        let ax = opts.truth_axes.unwrap_or(if trial.published.is_some() {
            TruthAxes::Neu
        } else {
            TruthAxes::Enu
        });
        axes = Some(ax);
        let (m, det) = truth.score(spill_e, ax, true).map_err(|e| e.with_trial(trial))?;
        a = m;
        d = det;
        a_smoothed = match spill_s {
            Some(sm) => truth.score(sm, ax, false).map_err(|e| e.with_trial(trial))?.0,
            // `smoothed`: the main figures are the smoothed ones
            None if opts.smoothed => a,
            None => None,
        };
    }
    let published = match &trial.published {
        Some(f) => published_for(f, &trial.name)?,
        None => None,
    };
    Ok(RecordingResult {
        name: trial.name.clone(),
        samples,
        loop_: loop_acc.finish(),
        armse: a,
        armse_smoothed: a_smoothed,
        detector: d,
        truth_axes: axes,
        published,
        truth_coverage,
    })
}

fn spill_error(trial: &Trial, error: std::io::Error) -> EvalError {
    EvalError::Spill { imu: trial.imu.display().to_string(), error }
}

/// Where the outputs of an evaluation go as they come.
struct Tracks<'a> {
    on_output: &'a mut dyn FnMut(&Output),
    /// The smoothed trajectory is the evaluated one.
    smoothed: bool,
    loop_acc: LoopAccumulator,
    samples: usize,
    spill_e: Option<Spill>,
    spill_s: Option<Spill>,
    /// The truth's time span, when there is truth.
    truth_span: Option<(f64, f64)>,
    /// First and last time of the evaluated outputs.
    t_range: Option<(f64, f64)>,
    /// Evaluated outputs inside the truth's span.
    in_span: usize,
}

impl Tracks<'_> {
    fn evaluated(&mut self, o: &Output) -> std::io::Result<()> {
        self.loop_acc.push(o.position_m);
        self.samples += 1;
        let t = o.time_s;
        self.t_range = Some(self.t_range.map_or((t, t), |(a, _)| (a, t)));
        if self.truth_span.is_some_and(|(g0, g1)| (g0..=g1).contains(&t)) {
            self.in_span += 1;
        }
        (self.on_output)(o);
        self.spill_e.as_mut().map_or(Ok(()), |s| s.push(o))
    }

    fn causal(&mut self, o: &Output) -> std::io::Result<()> {
        if self.smoothed { Ok(()) } else { self.evaluated(o) }
    }

    fn smoothed(&mut self, o: &Output) -> std::io::Result<()> {
        if self.smoothed {
            return self.evaluated(o);
        }
        self.spill_s.as_mut().map_or(Ok(()), |s| s.push(o))
    }
}

/// A trajectory kept on disk while the engine runs: per output its time,
/// position and still flag (33 bytes), in an anonymous temporary file that
/// disappears with it.
struct Spill {
    out: std::io::BufWriter<std::fs::File>,
    len: usize,
}

/// One spilled output: time, and `[x, y, z, still]` (still as 0/1, so that it
/// is interpolated as [`ins_core::eval::detector_metrics`] interpolates it).
type Point = (f64, [f64; 4]);

impl Spill {
    fn new() -> std::io::Result<Spill> {
        Ok(Spill { out: std::io::BufWriter::with_capacity(64 * 1024, tempfile::tempfile()?), len: 0 })
    }

    fn push(&mut self, o: &Output) -> std::io::Result<()> {
        use std::io::Write;
        let p = o.position_m;
        for v in [o.time_s, p.x, p.y, p.z] {
            self.out.write_all(&v.to_le_bytes())?;
        }
        self.out.write_all(&[u8::from(o.still)])?;
        self.len += 1;
        Ok(())
    }

    /// Read it back from the start (as often as needed).
    fn reader(&mut self) -> std::io::Result<SpillReader> {
        use std::io::{Seek, Write};
        self.out.flush()?;
        let mut f = self.out.get_ref().try_clone()?;
        f.seek(std::io::SeekFrom::Start(0))?;
        Ok(SpillReader {
            input: std::io::BufReader::with_capacity(64 * 1024, f),
            left: self.len,
            error: None,
        })
    }
}

/// The points of a [`Spill`], in order; an I/O error ends them and is kept.
struct SpillReader {
    input: std::io::BufReader<std::fs::File>,
    left: usize,
    error: Option<std::io::Error>,
}

impl Iterator for SpillReader {
    type Item = Point;

    fn next(&mut self) -> Option<Point> {
        use std::io::Read;
        if self.left == 0 || self.error.is_some() {
            return None;
        }
        let mut b = [0u8; 33];
        if let Err(e) = self.input.read_exact(&mut b) {
            self.error = Some(e);
            return None;
        }
        self.left -= 1;
        let f = |k: usize| {
            let mut x = [0u8; 8];
            x.copy_from_slice(&b[8 * k..8 * k + 8]);
            f64::from_le_bytes(x)
        };
        Some((f(0), [f(1), f(2), f(3), f64::from(b[32])]))
    }
}

/// The truth of a trial: its file, checked whole once (every row, the
/// columns the evaluation needs) and read again for each pass.
struct TruthFile {
    path: PathBuf,
    rows: usize,
    time: usize,
    xyz: [usize; 3],
    label: Option<usize>,
    still_from: Option<usize>,
    names: Vec<String>,
    /// First and last time of the rows (none without rows).
    span: Option<(f64, f64)>,
}

/// Points of chosen truth columns (`(time, [values])`); an error ends them
/// and is kept.
struct TruthPoints<const N: usize> {
    rows: crate::truth::TruthRows<std::io::BufReader<std::fs::File>>,
    time: usize,
    columns: [usize; N],
    error: std::cell::RefCell<Option<TruthError>>,
}

impl<const N: usize> Iterator for TruthPoints<N> {
    type Item = (f64, [f64; N]);

    fn next(&mut self) -> Option<Self::Item> {
        match self.rows.next_row() {
            Ok(Some(row)) => Some((row[self.time], self.columns.map(|c| row[c]))),
            Ok(None) => None,
            Err(e) => {
                self.error.borrow_mut().get_or_insert(e);
                None
            }
        }
    }
}

impl<const N: usize> TruthPoints<N> {
    fn check(&self) -> Result<(), TruthError> {
        self.error.borrow_mut().take().map_or(Ok(()), Err)
    }
}

/// An error of a metrics pass.
enum PassError {
    Truth(TruthError),
    Spill(std::io::Error),
}

impl PassError {
    fn with_trial(self, trial: &Trial) -> EvalError {
        match self {
            PassError::Truth(e) => EvalError::Truth(e),
            PassError::Spill(e) => spill_error(trial, e),
        }
    }
}

impl TruthFile {
    fn scan(path: &Path, opts: &EvalOptions) -> Result<TruthFile, TruthError> {
        let mut rows = crate::truth::open_truth_file(path)?;
        let time = rows.index("Time (s)")?;
        let xyz = [rows.index("X (m)")?, rows.index("Y (m)")?, rows.index("Z (m)")?];
        let label = rows.index(&opts.truth_column).ok();
        let still_from = opts.still_from.as_deref().and_then(|c| rows.index(c).ok());
        let mut n = 0;
        let mut span: Option<(f64, f64)> = None;
        while let Some(row) = rows.next_row()? {
            let t = row[time];
            span = Some(span.map_or((t, t), |(a, _)| (a, t)));
            n += 1;
        }
        Ok(TruthFile {
            path: path.to_path_buf(),
            rows: n,
            time,
            xyz,
            label,
            still_from,
            names: rows.names().to_vec(),
            span,
        })
    }

    fn missing(&self, column: &str) -> TruthError {
        TruthError::MissingColumn {
            name: self.path.display().to_string(),
            column: column.to_string(),
            found: self.names.join(", "),
        }
    }

    /// The time and `columns` of every row, from the start.
    fn rows<const N: usize>(&self, time: usize, columns: [usize; N]) -> Result<TruthPoints<N>, TruthError> {
        Ok(TruthPoints {
            rows: crate::truth::open_truth_file(&self.path)?,
            time,
            columns,
            error: Default::default(),
        })
    }

    /// Call `f(truth time, estimate [x, y, z, still], truth ENU position,
    /// truth label)` for every truth sample, with the spilled estimate on the
    /// truth's samples (paired by index when the lengths agree, interpolated
    /// onto the truth times otherwise, as [`ins_core::eval::armse`]).
    fn pass(
        &self,
        spill: &mut Spill,
        axes: TruthAxes,
        mut f: impl FnMut(f64, [f64; 4], Vector3<f64>, f64),
    ) -> Result<(), PassError> {
        let label = self.label.unwrap_or(self.time);
        let [x, y, z] = self.xyz;
        let mut truth = self.rows(self.time, [x, y, z, label]).map_err(PassError::Truth)?;
        let enu = |g: [f64; 4]| {
            let v = Vector3::new(g[0], g[1], g[2]);
            match axes {
                TruthAxes::Enu => v,
                TruthAxes::Neu => Vector3::new(v.y, v.x, v.z),
            }
        };
        let est = spill.reader().map_err(PassError::Spill)?;
        if spill.len == self.rows {
            let mut est = est;
            for ((t, g), (_, e)) in truth.by_ref().zip(est.by_ref()) {
                f(t, e, enu(g), g[3]);
            }
            if let Some(e) = est.error {
                return Err(PassError::Spill(e));
            }
        } else {
            let mut est = Interp::new(est);
            for (t, g) in truth.by_ref() {
                let e = est.at(t).unwrap_or([f64::NAN; 4]);
                f(t, e, enu(g), g[3]);
            }
            if let Some(e) = est.source().error.as_ref() {
                return Err(PassError::Spill(std::io::Error::new(e.kind(), e.to_string())));
            }
        }
        truth.check().map_err(PassError::Truth)
    }

    /// ARMSE of a spilled trajectory and, with `detector`, the agreement of
    /// its still labels with the truth's label column.
    fn score(
        &self,
        mut spill: Spill,
        axes: TruthAxes,
        detector: bool,
    ) -> Result<(Option<ArmseMetrics>, Option<DetectorMetrics>), PassError> {
        let mut first = ArmseFirstPass::default();
        let mut det = DetectorAccumulator::default();
        let score_labels = detector && self.label.is_some();
        self.pass(&mut spill, axes, |t, e, g, label| {
            first.push(t, Vector3::new(e[0], e[1], e[2]), g);
            if score_labels {
                det.push(e[3] > 0.5, label);
            }
        })?;
        let second = if spill.len < 2 || self.rows < 2 { None } else { first.finish() };
        let armse = match second {
            Some(mut second) => {
                self.pass(&mut spill, axes, |_, e, g, _| second.push(Vector3::new(e[0], e[1], e[2]), g))?;
                Some(second.finish())
            }
            None => None,
        };
        Ok((armse, score_labels.then(|| det.finish())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    /// A still recording of `n` samples at 100 Hz and, optionally, its truth.
    fn write_trial(dir: &Path, name: &str, n: usize, truth: bool) -> PathBuf {
        let imu = dir.join(format!("{name}_imu.csv"));
        let mut f = std::fs::File::create(&imu).unwrap();
        writeln!(f, "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)").unwrap();
        for k in 0..n {
            writeln!(f, "{},0,0,0,0,0,1", k as f64 * 0.01).unwrap();
        }
        if truth {
            let mut g = std::fs::File::create(dir.join(format!("{name}_truth.csv"))).unwrap();
            writeln!(g, "Time (s),X (m),Y (m),Z (m),Still vicon").unwrap();
            for k in 0..n {
                writeln!(g, "{},0,0,0,1", k as f64 * 0.01).unwrap();
            }
        }
        imu
    }

    #[test]
    fn folders_pair_recordings_with_their_truth() {
        let d = tempfile::tempdir().unwrap();
        write_trial(d.path(), "b", 10, true);
        write_trial(d.path(), "a", 10, false);
        let trials = find_trials(&[d.path()]).unwrap();
        let names: Vec<&str> = trials.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        assert!(trials[0].truth.is_none() && trials[1].truth.is_some());
        assert!(trials.iter().all(|t| t.published.is_none()));
        let empty = tempfile::tempdir().unwrap();
        let e = find_trials(&[empty.path()]).unwrap_err();
        assert!(e.to_string().contains("no recording found"), "{e}");
    }

    #[test]
    fn a_negative_label_leaves_the_sample_to_the_detector() {
        let d = tempfile::tempdir().unwrap();
        let imu = write_trial(d.path(), "still", 600, false);
        // an oracle column: the engine's own detector (−1) but for a span
        // labelled moving (0) at samples 400–449
        let mut g = std::fs::File::create(d.path().join("still_truth.csv")).unwrap();
        writeln!(g, "Time (s),X (m),Y (m),Z (m),Still vicon,Oracle,Own").unwrap();
        for k in 0..600 {
            let oracle = if (400..450).contains(&k) { 0 } else { -1 };
            writeln!(g, "{},0,0,0,1,{oracle},-1", k as f64 * 0.01).unwrap();
        }
        drop(g);
        let trial = Trial::of(&imu);
        let build = |c: Config| Engine::new(c);
        let run = |col: Option<&str>| {
            let opts = EvalOptions { still_from: col.map(Into::into), ..EvalOptions::default() };
            evaluate_trial(&trial, Config::default(), &opts, build).unwrap().outputs
        };
        let (own, all_own, oracle) = (run(None), run(Some("Own")), run(Some("Oracle")));
        let still = |o: &[Output]| o.iter().map(|o| o.still).collect::<Vec<_>>();
        assert_eq!(still(&own), still(&all_own));
        assert!(own.iter().zip(&all_own).all(|(a, b)| a.position_m == b.position_m));
        assert!(own.iter().all(|o| o.still));
        let s = still(&oracle);
        // the own decisions just before the span see it in their look-ahead
        // (4 samples, `erode`)
        assert!(s[..396].iter().all(|&x| x) && s[450..].iter().all(|&x| x), "{s:?}");
        assert!(s[396..400].iter().all(|&x| !x), "{s:?}");
        assert!(s[400..450].iter().all(|&x| !x), "{s:?}");
    }

    #[test]
    fn a_still_trial_scores_zero_and_errors_name_their_file() {
        let d = tempfile::tempdir().unwrap();
        let imu = write_trial(d.path(), "still", 600, true);
        let trial = Trial::of(&imu);
        let build = |c: Config| Engine::new(c);
        let ev = evaluate_trial(&trial, Config::default(), &EvalOptions::default(), build).unwrap();
        let r = &ev.result;
        assert_eq!(r.samples, 600);
        assert_eq!(ev.outputs.len(), 600);
        assert!(r.loop_.loop_error_2d_m < 1e-6, "{r:?}");
        assert!(r.armse.unwrap().armse_2d_m < 1e-6 && r.armse_smoothed.is_some(), "{r:?}");
        assert!(r.detector.unwrap().f1 > 0.99, "{r:?}");
        assert_eq!(r.truth_axes, Some(TruthAxes::Enu));
        let report = Report::new(vec![r.clone(), r.clone()]);
        assert_eq!(report.totals.recordings, 2);
        assert_eq!(report.totals.mean_armse_2d_m, Some(r.armse.unwrap().armse_2d_m));

        // a label column the truth does not have
        let opts = EvalOptions { still_from: Some("Still shoe".into()), ..EvalOptions::default() };
        let e = evaluate_trial(&trial, Config::default(), &opts, build).unwrap_err();
        assert!(e.to_string().contains("Still shoe") && e.to_string().contains("still_truth.csv"), "{e}");
        // labels asked for a recording without truth
        let alone = write_trial(d.path(), "alone", 50, false);
        let e = evaluate_trial(&Trial::of(&alone), Config::default(), &opts, build).unwrap_err();
        assert!(
            matches!(e, EvalError::NoTruthForLabels { .. }) && e.to_string().contains("alone_imu.csv"),
            "{e}"
        );
        // an engine that cannot be built
        let e = evaluate_trial(&trial, Config::default(), &EvalOptions::default(), |_| Err("no model"))
            .unwrap_err();
        assert!(e.to_string().contains("still_imu.csv: no model"), "{e}");
        // a broken published file
        std::fs::write(d.path().join(PUBLISHED_FILE), "{ not json").unwrap();
        let e =
            evaluate_trial(&Trial::of(&imu), Config::default(), &EvalOptions::default(), build).unwrap_err();
        assert!(e.to_string().contains(PUBLISHED_FILE), "{e}");
    }
}
