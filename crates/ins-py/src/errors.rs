//! The exception hierarchy of `ins_py`, one class per core error kind:
//!
//! ```text
//! InsError (Exception)
//! ├── ConfigError          ins_core::config::ConfigError, EngineError::Config
//! ├── ReadError            ins_serial::ReadError, I/O errors reading a file
//! │   └── MissingFileError also a FileNotFoundError: the file does not exist
//! ├── EngineError          an engine that cannot run (e.g. busy after a panic)
//! ├── ModelError           EngineError::ModelRequired, ins_core::tdnn::TdnnError (model files)
//! ├── InputError           ins_core::batch::InputError: shapes, dtypes, NaN; training data
//! └── CalibrationError     a calibration file that cannot be used, data that support no fit
//! ```
//!
//! Every exception carries the core error's message unchanged.

use pyo3::exceptions::{PyException, PyFileNotFoundError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

pyo3::create_exception!(ins_py, InsError, PyException, "Base class of every error raised by ins_py.");
pyo3::create_exception!(
    ins_py,
    ConfigError,
    InsError,
    "A configuration that does not parse, names an unknown field or holds an invalid value."
);
pyo3::create_exception!(
    ins_py,
    ReadError,
    InsError,
    "A recording or file that cannot be read (the message starts with the path)."
);
pyo3::create_exception!(ins_py, EngineError, InsError, "The engine cannot run.");
pyo3::create_exception!(
    ins_py,
    ModelError,
    InsError,
    "A network model is missing or invalid: the `ann` modes without one, or a model file that cannot be used (the message names the array)."
);
pyo3::create_exception!(
    ins_py,
    InputError,
    InsError,
    "Input arrays of the wrong type, dtype or shape, or holding NaN or infinity."
);

pyo3::create_exception!(
    ins_py,
    CalibrationError,
    InsError,
    "A calibration file that does not parse or does not fit the configuration, or data that support no calibration (the message says which sensor and why)."
);

static MISSING_FILE: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// `MissingFileError(ReadError, FileNotFoundError)`: two bases, which
/// `create_exception!` cannot express, so it is made with `type()`.
fn missing_file_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    MISSING_FILE
        .get_or_try_init(py, || {
            let bases = PyTuple::new(py, [py.get_type::<ReadError>(), py.get_type::<PyFileNotFoundError>()])?;
            let dict = PyDict::new(py);
            dict.set_item("__module__", "ins_py")?;
            dict.set_item(
                "__doc__",
                "A file that does not exist: both an ins_py.ReadError and a FileNotFoundError.",
            )?;
            let ty = py.get_type::<PyType>().call1(("MissingFileError", bases, dict))?;
            Ok(ty.cast_into::<PyType>()?.unbind())
        })
        .map(|t| t.bind(py))
}

/// Add the classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InsError", py.get_type::<InsError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("ReadError", py.get_type::<ReadError>())?;
    m.add("MissingFileError", missing_file_type(py)?)?;
    m.add("EngineError", py.get_type::<EngineError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("CalibrationError", py.get_type::<CalibrationError>())?;
    Ok(())
}

/// A `MissingFileError` with `message` and `errno` ENOENT.
fn missing_file(message: String) -> PyErr {
    Python::attach(|py| match missing_file_type(py) {
        Ok(ty) => {
            let err = PyErr::from_type(ty.clone(), (message,));
            // errno only: setting `filename` would make str() ignore the message
            match err.value(py).setattr("errno", 2) {
                Ok(()) => err,
                Err(e) => e,
            }
        }
        Err(e) => e,
    })
}

/// A reader error: `MissingFileError` when the file does not exist, else `ReadError`.
pub fn read_error(e: ins_serial::ReadError) -> PyErr {
    match &e {
        ins_serial::ReadError::Open { error, .. } if error.kind() == std::io::ErrorKind::NotFound => {
            missing_file(e.to_string())
        }
        _ => ReadError::new_err(e.to_string()),
    }
}

/// An I/O error on `path` (configuration files): same classes as [`read_error`].
pub fn io_error(what: &str, path: &str, e: std::io::Error) -> PyErr {
    let message = format!("cannot read {what} {path}: {e}");
    if e.kind() == std::io::ErrorKind::NotFound { missing_file(message) } else { ReadError::new_err(message) }
}

/// A configuration error.
pub fn config_error(e: ins_core::config::ConfigError) -> PyErr {
    ConfigError::new_err(e.to_string())
}

/// An engine construction error, by variant.
pub fn engine_error(e: ins_core::engine::EngineError) -> PyErr {
    match e {
        ins_core::engine::EngineError::ModelRequired(_) => ModelError::new_err(e.to_string()),
        ins_core::engine::EngineError::Config(c) => config_error(c),
    }
}

/// A batch input error.
pub fn input_error(e: ins_core::batch::InputError) -> PyErr {
    InputError::new_err(e.to_string())
}

/// A model file that cannot be used: `ModelError` with the source and the
/// core's message, which names the array (`"m.npz: IW: expected shape …"`).
pub fn model_error(source: &str, e: ins_core::tdnn::TdnnError) -> PyErr {
    ModelError::new_err(format!("{source}: {e}"))
}

/// A training error: bad training data (`inputs`, `targets`) is an `InputError`,
/// settings that make no valid network a `ConfigError`.
pub fn train_error(e: ins_core::tdnn::TdnnError) -> PyErr {
    match &e {
        ins_core::tdnn::TdnnError::Invalid { array: "inputs" | "targets", .. } => {
            InputError::new_err(e.to_string())
        }
        _ => ConfigError::new_err(e.to_string()),
    }
}
