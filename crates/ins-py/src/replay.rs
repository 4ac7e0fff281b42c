//! `replay`: read a recording and run it through a fresh engine, as
//! `ins-cli replay` does.

use crate::config::Config;
use crate::engine::{Engine, Trajectory};
use crate::io::{Recording, read};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Replay a recording (a path, or a ``Recording`` from ``read``) through a new
/// ``Engine(config)`` and return its ``Trajectory``, with the same outputs as
/// ``ins-cli replay``. Keyword ``overrides`` set top-level configuration keys on
/// a copy of ``config``: ``replay(path, mode="uog")``. ``model`` (a ``TdnnModel``
/// or a path) is the network of the ``ann`` modes, as in ``Engine``:
/// ``replay(path, mode="ann", model="models/default.npz")``.
#[pyfunction]
#[pyo3(signature = (source, config=None, *, format="auto", model=None, **overrides))]
pub fn replay(
    py: Python<'_>,
    source: &Bound<'_, PyAny>,
    config: Option<&Config>,
    format: &str,
    model: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Trajectory> {
    let mut cfg = config.cloned().unwrap_or(Config { inner: ins_core::Config::default() });
    cfg.apply(overrides)?;
    let engine = Engine::new(py, Some(&cfg), model)?;
    match source.cast::<Recording>() {
        Ok(rec) => engine.process_recording(py, rec.get(), true),
        Err(_) => {
            let rec = read(py, source.extract::<PathBuf>()?, format, Some(&cfg))?;
            engine.process_recording(py, &rec, true)
        }
    }
}
