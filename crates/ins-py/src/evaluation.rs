//! `evaluate` and the metric functions: `ins-cli eval` for Python, with the
//! same runner (`ins_serial::evaluation`) and metrics (`ins_core::eval`), so
//! the numbers are those of the command line.

use crate::arrays::{array, c_order, flat};
use crate::config::Config;
use crate::errors::{InputError, ReadError, read_error};
use ins_core::eval::TruthAxes;
use ins_serial::evaluation::{EvalError, EvalOptions, Report, evaluate_trial_with, find_trials};
use nalgebra::Vector3;
use pyo3::prelude::*;
use std::path::PathBuf;

/// A serialisable value as Python objects through `json.loads`: the same keys
/// and numbers as the JSON the command line writes.
fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| InputError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

fn eval_error(e: EvalError) -> PyErr {
    match e {
        EvalError::Read(e) => read_error(e),
        EvalError::Truth(e) => ReadError::new_err(e.to_string()),
        EvalError::List { .. } | EvalError::Published { .. } | EvalError::Spill { .. } => {
            ReadError::new_err(e.to_string())
        }
        EvalError::NoRecording { .. } | EvalError::NoTruthForLabels { .. } => {
            InputError::new_err(e.to_string())
        }
        EvalError::Engine { .. } => crate::errors::EngineError::new_err(e.to_string()),
    }
}

fn parse_axes(truth_axes: &str) -> PyResult<Option<TruthAxes>> {
    if truth_axes == "auto" {
        return Ok(None);
    }
    truth_axes
        .parse()
        .map(Some)
        .map_err(|e: String| InputError::new_err(format!("truth_axes: {e} (or \"auto\")")))
}

/// Accuracy on recordings with or without truth, as ``ins-cli eval``: each
/// path is a recording or a folder of ``*_imu.csv`` + ``*_truth.csv`` pairs
/// (the layout of the pyshoe VICON trials). Returns the dict of ``ins-cli eval
/// --json``: ``{"results": [per recording: name, samples, loop_, armse,
/// armse_smoothed, detector, truth_axes, published], "totals": {means}}``.
/// ``config`` and ``model`` as for ``Engine``; ``truth_column`` is the label the
/// detector is scored against; ``truth_axes`` "auto", "enu" or "neu";
/// ``still_from`` a truth column that drives the filter instead of the
/// detector; ``smoothed`` evaluates the stride smoother's trajectory.
#[pyfunction]
#[pyo3(signature = (paths, config=None, *, model=None, truth_column="Still vicon", truth_axes="auto", still_from=None, smoothed=false))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<'py>(
    py: Python<'py>,
    paths: &Bound<'py, PyAny>,
    config: Option<&Config>,
    model: Option<&Bound<'py, PyAny>>,
    truth_column: &str,
    truth_axes: &str,
    still_from: Option<String>,
    smoothed: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let paths: Vec<PathBuf> = match paths.extract::<PathBuf>() {
        Ok(p) => vec![p],
        Err(_) => paths
            .extract::<Vec<PathBuf>>()
            .map_err(|_| InputError::new_err("paths: expected a path or a list of paths"))?,
    };
    let opts = EvalOptions {
        truth_column: truth_column.to_string(),
        truth_axes: parse_axes(truth_axes)?,
        smoothed,
        still_from,
    };
    let (cfg, model) = crate::engine::prepare(py, config, model)?;
    // a configuration no engine can run (an `ann` mode without a model) fails
    // here with its own exception class, before any file is read
    ins_core::tdnn::engine_for(cfg.clone(), model.clone()).map_err(crate::errors::engine_error)?;
    let report = py.detach(|| -> Result<Report, EvalError> {
        let trials = find_trials(&paths)?;
        let mut results = Vec::with_capacity(trials.len());
        for t in &trials {
            let build = |c| ins_core::tdnn::engine_for(c, model.clone());
            results.push(evaluate_trial_with(t, cfg.clone(), &opts, build, |_| {})?);
        }
        Ok(Report::new(results))
    });
    to_python(py, &report.map_err(eval_error)?)
}

fn positions(name: &'static str, obj: &Bound<'_, PyAny>, n: Option<usize>) -> PyResult<Vec<Vector3<f64>>> {
    let a = array::<f64>(name, obj, n, Some(3))?;
    let c = c_order(a.as_array());
    Ok(flat(&c).chunks_exact(3).map(|v| Vector3::new(v[0], v[1], v[2])).collect())
}

fn times(name: &'static str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let a = array::<f64>(name, obj, None, None)?;
    let c = c_order(a.as_array());
    Ok(flat(&c).to_vec())
}

/// pyshoe's ARMSE of an estimated track against the truth, as ``ins-cli
/// eval`` computes it: ``time`` (N,) and ``position`` (N, 3) the estimate
/// (ENU, metres), ``truth_time`` (M,) and ``truth_position`` (M, 3), read in
/// ``truth_axes`` ("enu", or "neu" for the pyshoe VICON truth). The estimate is
/// resampled onto the truth times when N differs from M. Returns the dict of
/// ``armse`` in ``evaluate`` (``armse_2d_m``, ``armse_3d_m``,
/// ``final_error_2d_m``, ``alignment_time_s``, ``alignment_rotation_deg``,
/// ``armse_2d_fitted_heading_m``).
#[pyfunction]
#[pyo3(signature = (time, position, truth_time, truth_position, truth_axes="enu"))]
pub fn armse<'py>(
    py: Python<'py>,
    time: &Bound<'py, PyAny>,
    position: &Bound<'py, PyAny>,
    truth_time: &Bound<'py, PyAny>,
    truth_position: &Bound<'py, PyAny>,
    truth_axes: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let t = times("time", time)?;
    let p = positions("position", position, Some(t.len()))?;
    let gt_t = times("truth_time", truth_time)?;
    let gt_p = positions("truth_position", truth_position, Some(gt_t.len()))?;
    let axes = parse_axes(truth_axes)?.ok_or_else(|| {
        InputError::new_err("truth_axes: \"enu\" or \"neu\" (\"auto\" needs the trial's folder)")
    })?;
    let gt_enu = ins_core::eval::truth_to_enu(&gt_p, axes);
    let m = ins_core::eval::armse(&t, &p, &gt_t, &gt_enu).ok_or_else(|| {
        InputError::new_err("armse: the estimate and the truth need at least 2 samples each")
    })?;
    to_python(py, &m)
}

/// Closed-loop error and path length of a track ``position`` (N, 3), metres:
/// the dict of ``loop_`` in ``evaluate``.
#[pyfunction]
pub fn loop_metrics<'py>(py: Python<'py>, position: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    to_python(py, &ins_core::eval::loop_metrics(&positions("position", position, None)?))
}

/// Agreement of still decisions with a truth label: ``time`` (N,) and
/// ``still`` (N,) bool, ``truth_time`` (M,) and ``truth_still`` (M,) (still
/// where above 0.5). Returns the dict of ``detector`` in ``evaluate``
/// (``precision``, ``recall``, ``f1``, ``false_still_of_moving``).
#[pyfunction]
pub fn detector_metrics<'py>(
    py: Python<'py>,
    time: &Bound<'py, PyAny>,
    still: &Bound<'py, PyAny>,
    truth_time: &Bound<'py, PyAny>,
    truth_still: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let t = times("time", time)?;
    let s = array::<bool>("still", still, Some(t.len()), None)?;
    let s = flat(&c_order(s.as_array())).to_vec();
    let gt_t = times("truth_time", truth_time)?;
    let l = array::<f64>("truth_still", truth_still, Some(gt_t.len()), None)?;
    let l = flat(&c_order(l.as_array())).to_vec();
    to_python(py, &ins_core::eval::detector_metrics(&t, &s, &gt_t, &l))
}
