//! `Calibration`: read, write, estimate and apply `calibration.toml`
//! (`ins_core::calibration_file`, `ins_core::calibration_fit`,
//! docs/calibration.md). Conversion only: the fits, the file layout and the
//! correction are the core's.

use crate::arrays::{self, array, c_order, flat};
use crate::config::Config;
use crate::errors::{CalibrationError, io_error};
use crate::io::Recording;
use ins_core::calibration_file::{CalibrationFile, Methods, SensorCalibration};
use ins_core::calibration_fit::{EstimateOptions, FitSample, estimate};
use ins_core::units::AxisMap;
use nalgebra::Vector3;
use numpy::{PyArray2, ToPyArray};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// A corrected (N, 3) array, or None where no input was given.
type Corrected<'py> = Option<Bound<'py, PyArray2<f64>>>;

/// The calibration file's error as a `CalibrationError`, prefixed with its source.
fn file_error(source: &str, e: impl std::fmt::Display) -> PyErr {
    CalibrationError::new_err(format!("{source}: {e}"))
}

fn section<'py>(py: Python<'py>, s: &SensorCalibration) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("method", &s.method)?;
    d.set_item("offset", s.offset.to_vec().to_pyarray(py))?;
    d.set_item("matrix", PyArray2::from_vec2(py, &s.matrix.iter().map(|r| r.to_vec()).collect::<Vec<_>>())?)?;
    d.set_item("residual_rms", s.residual_rms)?;
    d.set_item("coverage", s.coverage)?;
    d.set_item("points", s.points)?;
    Ok(d)
}

fn alignment(name: &str) -> PyResult<AxisMap> {
    name.parse().map_err(|e| CalibrationError::new_err(format!("alignment: {e}")))
}

/// A sensor calibration: accelerometer and magnetometer corrections
/// ``matrix @ (raw - offset)``, the gyroscope bias seen while still, and the
/// site's field: the file ``ins-cli calibrate`` writes and ``--calibration``
/// loads (``docs/calibration.md``).
///
/// ``Calibration.load(path)`` / ``save(path)`` read and write the file;
/// ``Calibration.estimate(time, gyroscope, accelerometer, magnetometer)`` (or
/// ``from_recording(ins_py.read(path))``) fits one; ``apply(...)`` corrects
/// arrays; ``apply_to(config)`` gives a configuration that uses it, as
/// ``--calibration`` does. Problems raise ``CalibrationError``.
#[pyclass(module = "ins_py")]
#[derive(Clone)]
pub struct Calibration {
    /// The file.
    pub inner: CalibrationFile,
    /// Why sensors were not calibrated (estimates only).
    refusals: Vec<(String, String)>,
}

impl Calibration {
    /// Read and parse a file (errors name the path).
    pub fn read(path: &std::path::Path) -> PyResult<CalibrationFile> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| io_error("calibration", &name, e))?;
        CalibrationFile::from_toml(&text).map_err(|e| file_error(&name, e))
    }

    #[allow(clippy::too_many_arguments)]
    fn fit(
        samples: &[FitSample],
        source: Option<String>,
        config: Option<&Config>,
        field_ut: Option<f64>,
        acc_minmax: bool,
        mag_minmax: bool,
        still_dps: f64,
        still_s: f64,
    ) -> PyResult<Self> {
        let cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
        let field = field_ut.unwrap_or(cfg.calibration.local_field_ut);
        if !(field.is_finite() && field > 0.0) {
            return Err(CalibrationError::new_err(format!("field_ut must be positive, got {field}")));
        }
        if !(still_dps.is_finite() && still_dps > 0.0 && still_s.is_finite() && still_s > 0.0) {
            return Err(CalibrationError::new_err("still_dps and still_s must be positive"));
        }
        let mut opt = EstimateOptions { local_field_ut: field, ..EstimateOptions::default() };
        opt.poses.gyro_limit_dps = still_dps;
        opt.poses.min_still_s = still_s;
        let est = estimate(samples, &opt);
        let mut refusals = Vec::new();
        if let Err(e) = &est.acc {
            refusals.push(("accelerometer".to_string(), e.to_string()));
        }
        match &est.mag {
            Some(Err(e)) => refusals.push(("magnetometer".to_string(), e.to_string())),
            None => refusals.push(("magnetometer".to_string(), "no magnetometer data".to_string())),
            Some(Ok(_)) => {}
        }
        let methods = Methods { acc_minmax, mag_minmax };
        let inner = CalibrationFile::from_estimate(&est, field, cfg.alignment.body, source, methods);
        if inner.is_empty() {
            let why: Vec<String> = refusals.iter().map(|(s, e)| format!("{s}: {e}")).collect();
            return Err(CalibrationError::new_err(format!(
                "nothing could be calibrated ({})",
                why.join("; ")
            )));
        }
        Ok(Calibration { inner, refusals })
    }

    fn correct<'py>(
        &self,
        py: Python<'py>,
        name: &'static str,
        data: Option<&Bound<'py, PyAny>>,
        correction: Option<&SensorCalibration>,
    ) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let Some(obj) = data else { return Ok(None) };
        let a = array::<f64>(name, obj, None, Some(3))?;
        let n = arrays::rows(&a);
        let a = c_order(a.as_array());
        ins_core::batch::check_finite(name, flat(&a), 3).map_err(crate::errors::input_error)?;
        let body = self.inner.alignment;
        let affine = correction.map(SensorCalibration::affine);
        let x = flat(&a);
        let out: Vec<f64> = py.detach(|| {
            (0..n)
                .flat_map(|i| {
                    let v = body.apply(&Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]));
                    let c = affine.as_ref().map_or(v, |f| f.apply(&v));
                    [c.x, c.y, c.z]
                })
                .collect()
        });
        arrays::matrix(py, out, 3).map(Some)
    }
}

#[pymethods]
impl Calibration {
    /// Read a ``calibration.toml``. A missing file raises ``MissingFileError``,
    /// a malformed one ``CalibrationError`` naming the file and the field.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(Calibration { inner: Self::read(&path)?, refusals: Vec::new() })
    }

    /// Parse the text of a calibration file.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        let inner = CalibrationFile::from_toml(text).map_err(|e| file_error("calibration", e))?;
        Ok(Calibration { inner, refusals: Vec::new() })
    }

    /// The file as TOML text.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// Write the file (what ``ins-cli --calibration`` and ``Calibration.load`` read).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        std::fs::write(&path, self.inner.to_toml())
            .map_err(|e| CalibrationError::new_err(format!("cannot write {}: {e}", path.display())))
    }

    /// Estimate a calibration from arrays as ``ins_py.read`` returns them:
    /// ``time`` (N,) s, ``gyroscope`` (N, 3) deg/s, ``accelerometer`` (N, 3) g,
    /// ``magnetometer`` (N, 3) uT or None. The unit must have been held still
    /// in many orientations (``docs/calibration.md``). ``config`` gives the body
    /// alignment and the default local field; ``field_ut`` overrides the field
    /// the magnetometer is scaled to. Sensors the data cannot support are left
    /// out (``refusals`` says why); when none can be calibrated it raises
    /// ``CalibrationError``.
    #[staticmethod]
    #[pyo3(signature = (time, gyroscope, accelerometer, magnetometer=None, *, config=None, field_ut=None,
                        acc_minmax=false, mag_minmax=false, still_dps=3.0, still_s=0.5, source=None))]
    #[allow(clippy::too_many_arguments)]
    fn estimate(
        py: Python<'_>,
        time: &Bound<'_, PyAny>,
        gyroscope: &Bound<'_, PyAny>,
        accelerometer: &Bound<'_, PyAny>,
        magnetometer: Option<&Bound<'_, PyAny>>,
        config: Option<&Config>,
        field_ut: Option<f64>,
        acc_minmax: bool,
        mag_minmax: bool,
        still_dps: f64,
        still_s: f64,
        source: Option<String>,
    ) -> PyResult<Self> {
        let t = array::<f64>("time", time, None, None)?;
        let n = arrays::rows(&t);
        let g = array::<f64>("gyroscope", gyroscope, Some(n), Some(3))?;
        let a = array::<f64>("accelerometer", accelerometer, Some(n), Some(3))?;
        let m = magnetometer.map(|m| array::<f64>("magnetometer", m, Some(n), Some(3))).transpose()?;
        let (t, g, a) = (c_order(t.as_array()), c_order(g.as_array()), c_order(a.as_array()));
        let m = m.as_ref().map(|m| c_order(m.as_array()));
        // the same checks as Engine.process: finite values, increasing time
        let cols = ins_core::batch::Columns::new(flat(&t), flat(&g), flat(&a), m.as_ref().map(flat), None)
            .map_err(crate::errors::input_error)?;
        if cols.is_empty() {
            return Err(CalibrationError::new_err("no samples"));
        }
        let body = config.map(|c| c.inner.alignment.body).unwrap_or_default();
        let samples: Vec<FitSample> = cols.samples().map(|s| FitSample::aligned(&s, &body)).collect();
        py.detach(|| {
            Self::fit(&samples, source, config, field_ut, acc_minmax, mag_minmax, still_dps, still_s)
        })
    }

    /// ``estimate`` on the arrays of a ``Recording`` from ``ins_py.read``.
    #[staticmethod]
    #[pyo3(signature = (recording, *, config=None, field_ut=None, acc_minmax=false, mag_minmax=false,
                        still_dps=3.0, still_s=0.5))]
    #[allow(clippy::too_many_arguments)]
    fn from_recording(
        py: Python<'_>,
        recording: &Recording,
        config: Option<&Config>,
        field_ut: Option<f64>,
        acc_minmax: bool,
        mag_minmax: bool,
        still_dps: f64,
        still_s: f64,
    ) -> PyResult<Self> {
        let m = recording.magnetometer.as_ref().map(|m| m.bind(py).clone().into_any());
        Self::estimate(
            py,
            recording.time.bind(py).as_any(),
            recording.gyroscope.bind(py).as_any(),
            recording.accelerometer.bind(py).as_any(),
            m.as_ref(),
            config,
            field_ut,
            acc_minmax,
            mag_minmax,
            still_dps,
            still_s,
            Some(recording.source.clone()),
        )
    }

    /// Correct arrays as the engine does: the file's body alignment, then
    /// ``matrix @ (x - offset)`` of each sensor the file calibrates (a sensor it
    /// does not calibrate is only aligned). Inputs (N, 3) float64 as
    /// ``ins_py.read`` returns them; returns ``(accelerometer, magnetometer)``
    /// with ``None`` where no input was given.
    #[pyo3(signature = (accelerometer=None, magnetometer=None))]
    fn apply<'py>(
        &self,
        py: Python<'py>,
        accelerometer: Option<&Bound<'py, PyAny>>,
        magnetometer: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Corrected<'py>, Corrected<'py>)> {
        let acc = self.correct(py, "accelerometer", accelerometer, self.inner.accelerometer.as_ref())?;
        let mag = self.correct(
            py,
            "magnetometer",
            magnetometer,
            self.inner.magnetometer.as_ref().map(|m| &m.correction),
        )?;
        Ok((acc, mag))
    }

    /// A copy of ``config`` that uses this calibration (what ``--calibration``
    /// does: corrections replace min/max, the magnetometer's field becomes
    /// ``calibration.local_field_ut``, the site's declination
    /// ``calibration.declination_deg``). A file made for another alignment
    /// raises ``CalibrationError``.
    #[pyo3(signature = (config=None))]
    fn apply_to(&self, config: Option<&Config>) -> PyResult<Config> {
        let mut inner = config.map(|c| c.inner.clone()).unwrap_or_default();
        self.inner.apply_to(&mut inner).map_err(|e| file_error("calibration", e))?;
        Ok(Config { inner })
    }

    /// Accelerometer correction (g): dict with ``method``, ``offset`` (3,),
    /// ``matrix`` (3, 3), ``residual_rms``, ``coverage``, ``points``; or None.
    #[getter]
    fn accelerometer<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner.accelerometer.as_ref().map(|s| section(py, s)).transpose()
    }

    /// Magnetometer correction (uT): as ``accelerometer`` plus ``field_ut``,
    /// ``field_std_before_ut`` and ``field_std_after_ut``; or None.
    #[getter]
    fn magnetometer<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(m) = &self.inner.magnetometer else { return Ok(None) };
        let d = section(py, &m.correction)?;
        d.set_item("field_ut", m.field_ut)?;
        d.set_item("field_std_before_ut", m.field_std_before_ut)?;
        d.set_item("field_std_after_ut", m.field_std_after_ut)?;
        Ok(Some(d))
    }

    /// Gyroscope bias and spread while still, deg/s: dict with ``bias_dps`` and
    /// ``std_dps`` (3,); or None.
    #[getter]
    fn gyroscope<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(g) = &self.inner.gyroscope else { return Ok(None) };
        let d = PyDict::new(py);
        d.set_item("bias_dps", g.bias_dps.to_vec().to_pyarray(py))?;
        d.set_item("std_dps", g.std_dps.to_vec().to_pyarray(py))?;
        Ok(Some(d))
    }

    /// Body alignment the parameters belong to (e.g. ``"PXPYPZ"``).
    #[getter]
    fn alignment(&self) -> String {
        self.inner.alignment.to_string()
    }

    /// Set the alignment (only for a file whose parameters are in that frame).
    #[setter]
    fn set_alignment(&mut self, value: &str) -> PyResult<()> {
        self.inner.alignment = alignment(value)?;
        Ok(())
    }

    /// The recording it was estimated from, if recorded.
    #[getter]
    fn source(&self) -> Option<String> {
        self.inner.source.clone()
    }

    /// Sensors an estimate left out and why: ``{"accelerometer": "..."}``.
    #[getter]
    fn refusals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.refusals {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Calibration>().is_ok_and(|o| o.borrow().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        let name =
            |s: Option<&SensorCalibration>| s.map_or("None".to_string(), |s| format!("{:?}", s.method));
        format!(
            "Calibration(alignment={:?}, accelerometer={}, magnetometer={}, gyroscope={})",
            self.inner.alignment.to_string(),
            name(self.inner.accelerometer.as_ref()),
            name(self.inner.magnetometer.as_ref().map(|m| &m.correction)),
            if self.inner.gyroscope.is_some() { "bias" } else { "None" }
        )
    }
}
