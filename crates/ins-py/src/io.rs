//! `read` and `Recording`: `ins_serial::read_file` with the columns of
//! `ins_core::batch::SampleColumns` as numpy arrays.

use crate::arrays;
use crate::config::Config;
use crate::errors::{InputError, read_error};
use ins_core::batch::SampleColumns;
use ins_serial::Format;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// A recording read by ``read``: samples in physical units as numpy arrays,
/// and the lines that were rejected. ``inputs()`` gives the arrays as the
/// keyword arguments of ``Engine.process``. ``simulate`` returns a subclass.
#[pyclass(module = "ins_py", frozen, subclass)]
pub struct Recording {
    /// Time, s (N,).
    #[pyo3(get)]
    pub time: Py<PyArray1<f64>>,
    /// Angular rate, deg/s (N, 3).
    #[pyo3(get)]
    pub gyroscope: Py<PyArray2<f64>>,
    /// Specific force, g (N, 3).
    #[pyo3(get)]
    pub accelerometer: Py<PyArray2<f64>>,
    /// Magnetic field, uT (N, 3), or ``None`` when the recording has none
    /// (rows of NaN for samples without a reading).
    #[pyo3(get)]
    pub magnetometer: Option<Py<PyArray2<f64>>>,
    /// Button / label column (N,), or ``None``.
    #[pyo3(get)]
    pub button: Option<Py<PyArray1<bool>>>,
    /// 1-based source line of each sample (N,).
    #[pyo3(get)]
    pub line: Py<PyArray1<u64>>,
    /// The path as given.
    #[pyo3(get)]
    pub source: String,
    /// The format it was read as: ``"arduino"`` or ``"csv"``.
    #[pyo3(get)]
    pub format: String,
    /// Rejected lines by reason, e.g. ``{"field_count": 2}``.
    #[pyo3(get)]
    pub rejected_counts: Py<PyDict>,
    /// The first rejected lines as ``(line, reason, message)``.
    #[pyo3(get)]
    pub rejected: Vec<(u64, String, String)>,
    pub(crate) len: usize,
}

/// A core recording with its samples as columns (computed without the GIL).
pub fn columns(rec: ins_serial::Recording) -> (ins_serial::Recording, SampleColumns) {
    let cols = SampleColumns::from_samples(rec.records.iter().map(|r| &r.sample));
    (rec, cols)
}

impl Recording {
    /// A core recording and its samples as columns (``columns``), moved into numpy arrays.
    pub fn from_core(
        py: Python<'_>,
        (rec, cols): (ins_serial::Recording, SampleColumns),
    ) -> PyResult<Recording> {
        let counts = PyDict::new(py);
        for (reason, n) in rec.rejected_counts.iter() {
            counts.set_item(reason, n)?;
        }
        let n = cols.len();
        Ok(Recording {
            time: arrays::vector(py, cols.time).unbind(),
            gyroscope: arrays::matrix(py, cols.gyr_dps, 3)?.unbind(),
            accelerometer: arrays::matrix(py, cols.acc_g, 3)?.unbind(),
            magnetometer: cols.mag_ut.map(|m| arrays::matrix(py, m, 3).map(Bound::unbind)).transpose()?,
            button: cols.button.map(|b| arrays::vector(py, b).unbind()),
            line: arrays::vector(py, rec.records.iter().map(|r| r.line).collect()).unbind(),
            source: rec.source,
            format: rec.format.to_string(),
            rejected_counts: counts.unbind(),
            rejected: rec.rejected.into_iter().map(|r| (r.line, r.reason.to_string(), r.message)).collect(),
            len: n,
        })
    }
}

#[pymethods]
impl Recording {
    fn __len__(&self) -> usize {
        self.len
    }

    /// The sample arrays as a dict of the keyword arguments of ``Engine.process``:
    /// ``time``, ``gyroscope``, ``accelerometer``, ``magnetometer``, ``button``
    /// (the same arrays, not copies): ``engine.process(**rec.inputs())``.
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("time", self.time.bind(py))?;
        d.set_item("gyroscope", self.gyroscope.bind(py))?;
        d.set_item("accelerometer", self.accelerometer.bind(py))?;
        d.set_item("magnetometer", self.magnetometer.as_ref().map(|m| m.bind(py)))?;
        d.set_item("button", self.button.as_ref().map(|b| b.bind(py)))?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!("Recording(source={:?}, format={:?}, len={})", self.source, self.format, self.len)
    }
}

/// Read a recording: thesis Arduino lines or a CSV with units in its header
/// (the formats of ``ins-cli replay``; ``format`` is ``"auto"``, ``"arduino"``
/// or ``"csv"``). Raw Arduino values are converted with ``config``'s units
/// (default ``Config()``). Bad lines are skipped and counted in
/// ``rejected_counts``; a file that cannot be used raises ``ReadError``
/// (``MissingFileError`` when it does not exist). The GIL is released while reading.
#[pyfunction]
#[pyo3(signature = (path, format="auto", config=None))]
pub fn read(py: Python<'_>, path: PathBuf, format: &str, config: Option<&Config>) -> PyResult<Recording> {
    let format: Format = format
        .parse()
        .map_err(|e: ins_serial::format::UnknownFormatName| InputError::new_err(e.to_string()))?;
    let units = config.map(|c| c.inner.units).unwrap_or_default();
    let rec = py.detach(|| ins_serial::read_file(&path, format, &units).map(columns)).map_err(read_error)?;
    Recording::from_core(py, rec)
}
