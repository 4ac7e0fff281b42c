//! `ins_py._ins`: the Python bindings of the `ins` engine.
//!
//! Thin by rule: every `#[pyclass]` wraps one core type and each method
//! delegates to `ins-core` or `ins-serial`. What lives here is conversion only:
//! numpy arrays to checked [`ins_core::batch::Columns`] (zero-copy for
//! C-contiguous float64 arrays), core columns to numpy arrays (moved, not
//! copied), TOML values to Python objects, and core errors to the exception
//! classes of [`errors`]. Batch work releases the GIL.
//!
//! Modules mirror the Python API: [`errors`], [`config`], [`calibration`]
//! (`Calibration`), [`io`] (`read`),
//! [`engine`] (`Engine`, `Output`, `Trajectory`), [`replay`], [`tdnn`]
//! (`TdnnModel`, `train`), [`simulate`] (`simulate`, `Simulation`).

use pyo3::prelude::*;

pub mod arrays;
pub mod calibration;
pub mod config;
pub mod engine;
pub mod errors;
pub mod evaluation;
pub mod io;
pub mod replay;
pub mod simulate;
pub mod tdnn;

/// The native module `ins_py._ins`; `ins_py` re-exports everything.
#[pymodule]
fn _ins(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<config::Config>()?;
    m.add_class::<calibration::Calibration>()?;
    m.add_class::<io::Recording>()?;
    m.add_function(wrap_pyfunction!(io::read, m)?)?;
    m.add_class::<engine::Engine>()?;
    m.add_class::<engine::Output>()?;
    m.add_class::<engine::Trajectory>()?;
    m.add_function(wrap_pyfunction!(replay::replay, m)?)?;
    m.add_function(wrap_pyfunction!(evaluation::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(evaluation::armse, m)?)?;
    m.add_function(wrap_pyfunction!(evaluation::loop_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(evaluation::detector_metrics, m)?)?;
    m.add_class::<tdnn::TdnnModel>()?;
    m.add_function(wrap_pyfunction!(tdnn::train, m)?)?;
    m.add_function(wrap_pyfunction!(tdnn::training_data, m)?)?;
    m.add_class::<simulate::Simulation>()?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    Ok(())
}
