//! `Config`: wraps `ins_core::Config` (the TOML configuration, thesis defaults).
//! Keys are the TOML's dotted paths; values convert between TOML and Python
//! (bool, int, float, str, list, dict).

use crate::errors::{ConfigError, config_error, io_error};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;

/// A Python value as TOML.
fn to_toml(v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            t.insert(k.extract::<String>()?, to_toml(&x)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        return Ok(toml::Value::Array(v.try_iter()?.map(|x| to_toml(&x?)).collect::<PyResult<_>>()?));
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x)); // numpy scalars
    }
    Err(ConfigError::new_err(format!("unsupported configuration value {}", v.repr()?)))
}

/// A TOML value as Python.
fn to_py<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(a) => {
            PyList::new(py, a.iter().map(|x| to_py(py, x)).collect::<PyResult<Vec<_>>>()?)?.into_any()
        }
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// The engine configuration: the TOML file of ``ins-cli --config``, with the
/// thesis defaults (``ins-cli config --default``).
///
/// ``Config(**overrides)`` starts from the defaults and sets top-level keys:
/// ``Config(mode="uog", detector={"profile": "foot"})`` (a dict merges into its
/// section). Dotted keys index it: ``cfg["detector.foot.acc_limit_g"] = 0.06``;
/// assigning ``None`` (or ``del``) puts a field back to its default. Every change
/// is validated; errors raise ``ConfigError`` naming the field.
#[pyclass(module = "ins_py")]
#[derive(Clone)]
pub struct Config {
    /// The core configuration.
    pub inner: ins_core::Config,
}

impl Config {
    /// Apply keyword overrides.
    pub fn apply(&mut self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        for (k, v) in overrides.into_iter().flat_map(|d| d.iter()) {
            self.set(&k.extract::<String>()?, &v)?;
        }
        Ok(())
    }
}

#[pymethods]
impl Config {
    #[new]
    #[pyo3(signature = (**overrides))]
    fn new(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut c = Config { inner: ins_core::Config::default() };
        c.apply(overrides)?;
        Ok(c)
    }

    /// Read a TOML file (fields not given keep their defaults), then apply
    /// ``overrides``. A missing file raises ``MissingFileError``.
    #[staticmethod]
    #[pyo3(signature = (path, **overrides))]
    fn load(path: PathBuf, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|e| io_error("configuration", &name, e))?;
        let inner =
            ins_core::Config::from_toml(&text).map_err(|e| ConfigError::new_err(format!("{name}: {e}")))?;
        let mut c = Config { inner };
        c.apply(overrides)?;
        Ok(c)
    }

    /// Parse TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Ok(Config { inner: ins_core::Config::from_toml(text).map_err(config_error)? })
    }

    /// The configuration as TOML text (every field; ``Config.from_toml`` reads it back).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The configuration as nested dicts (unset optional fields are absent).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match self.inner.get("") {
            Some(v) => to_py(py, &v),
            None => Ok(PyDict::new(py).into_any()),
        }
    }

    /// The value at a dotted key, or ``default`` when the key names no field
    /// or an unset optional field.
    #[pyo3(signature = (key, default=None))]
    fn get<'py>(
        &self,
        py: Python<'py>,
        key: &str,
        default: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        match self.inner.get(key) {
            Some(v) => Ok(Some(to_py(py, &v)?)),
            None => Ok(default),
        }
    }

    /// Set the field at a dotted key (``None``: back to its default); validated.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        if value.is_none() {
            return self.reset(key);
        }
        self.inner.set(key, to_toml(value)?).map_err(config_error)
    }

    /// Put the field or section at a dotted key back to its default.
    fn reset(&mut self, key: &str) -> PyResult<()> {
        self.inner.reset(key).map_err(config_error)
    }

    /// Set several top-level keys, as the constructor does.
    #[pyo3(signature = (**overrides))]
    fn update(&mut self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        self.apply(overrides)
    }

    /// An independent copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    /// Processing mode: ``uog``, ``sillystatus``, ``ann``, ``ann-sillystatus`` or ``zupt``.
    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.mode.name()
    }

    #[setter(mode)]
    fn set_mode(&mut self, mode: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set("mode", mode)
    }

    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        match self.inner.get(key) {
            Some(v) => to_py(py, &v),
            None => Err(pyo3::exceptions::PyKeyError::new_err(format!(
                "{key}: not a configuration field, or an optional field that is unset"
            ))),
        }
    }

    fn __setitem__(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set(key, value)
    }

    fn __delitem__(&mut self, key: &str) -> PyResult<()> {
        self.reset(key)
    }

    fn __contains__(&self, key: &str) -> bool {
        self.inner.get(key).is_some()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Config>().is_ok_and(|o| o.borrow().inner == self.inner)
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Config(mode={:?}, profile={:?})",
            self.inner.mode.name(),
            self.inner
                .get("detector.profile")
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default()
        )
    }
}
