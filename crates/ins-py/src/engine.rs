//! `Engine` (wraps `ins_core::Engine`), `Output` (wraps `ins_core::Output`) and
//! `Trajectory` (the numpy form of `ins_core::batch::Trajectory`).

use crate::arrays::{self, array, c_order, flat};
use crate::config::Config;
use crate::errors::{EngineError, engine_error, input_error};
use crate::io::Recording;
use crate::tdnn::TdnnModel;
use ins_core::batch::{self, Columns};
use ins_core::engine::EngineStats;
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex, MutexGuard};

/// The engine counters as a dict.
pub fn stats_dict<'py>(py: Python<'py>, s: &EngineStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("samples_in", s.samples_in)?;
    d.set_item("rejected_nonfinite", s.rejected_nonfinite)?;
    d.set_item("rejected_out_of_range", s.rejected_out_of_range)?;
    d.set_item("clock_restarts", s.clock_restarts)?;
    d.set_item("outputs", s.outputs)?;
    d.set_item("still_outputs", s.still_outputs)?;
    d.set_item("duplicates", s.duplicates)?;
    d.set_item("gaps", s.gaps)?;
    d.set_item("longest_gap_s", s.longest_gap_s)?;
    d.set_item("calibrations", s.calibrations)?;
    d.set_item("startup_restarts", s.startup_restarts)?;
    d.set_item("startup_timeouts", s.startup_timeouts)?;
    d.set_item("soft_updates", s.soft_updates)?;
    d.set_item("soft_rejected", s.soft_rejected)?;
    d.set_item("mag_heading_updates", s.mag_heading_updates)?;
    d.set_item("mag_gate_rejections", s.mag_gate_rejections)?;
    d.set_item("singular_samples", s.singular_samples)?;
    d.set_item("foot_profile_since", s.foot_profile_since)?;
    d.set_item("prewalk_replays", s.prewalk_replays)?;
    d.set_item("prewalk_replayed_samples", s.prewalk_replayed_samples)?;
    d.set_item("rate_hz", s.rate_hz)?;
    d.set_item("mount", s.carried.name())?;
    d.set_item("mount_switches", s.mount_switches)?;
    d.set_item("mount_since", s.mount_since)?;
    d.set_item("speed_bounded", s.speed_bounded)?;
    d.set_item("filter_speed_bounded", s.filter_speed_bounded)?;
    d.set_item("steps", s.pdr.steps)?;
    d.set_item("step_distance_m", s.pdr.distance_m)?;
    d.set_item("step_candidates_dropped", s.pdr.candidates_dropped)?;
    Ok(d)
}

/// The navigation engine: one per stream.
///
/// ``Engine(config=None, model=None)`` builds an engine for ``config`` (default:
/// ``Config()``). ``model`` (a ``TdnnModel`` or the path of a model file; else
/// the file named by the configuration's ``ann.model``, relative to the working
/// directory) is the network detector: the ``ann`` and ``ann-sillystatus``
/// modes and ``eskf`` with ``eskf.detector = "ann"`` need one (``ModelError``
/// without); in the other modes it only fills ``nn_raw`` / ``nn_filtered``.
/// ``step`` feeds one sample (streaming); ``process`` feeds whole numpy arrays
/// with the GIL released and returns a ``Trajectory``. Outputs are delayed by
/// ``delay`` samples (the SillyStatus look-ahead); ``finish`` drains them.
/// An engine may be shared between threads: calls on one engine take turns;
/// separate engines run in parallel.
#[pyclass(module = "ins_py", frozen)]
pub struct Engine {
    inner: Mutex<ins_core::Engine>,
}

/// The core configuration of `config` (the default when `None`) with its
/// `calibration.file` applied, as the CLI loads it (`--calibration`), and the
/// network of the `ann` modes (for `ins_core::tdnn::engine_for`): `model` (a
/// `TdnnModel` or a path), else `ann.model`.
pub(crate) fn prepare(
    py: Python<'_>,
    config: Option<&Config>,
    model: Option<&Bound<'_, PyAny>>,
) -> PyResult<(ins_core::Config, Option<Arc<ins_core::tdnn::TdnnModel>>)> {
    let mut cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
    if let Some(path) = cfg.calibration.file.clone() {
        let file = crate::calibration::Calibration::read(std::path::Path::new(&path))?;
        file.apply_to(&mut cfg)
            .map_err(|e| crate::errors::CalibrationError::new_err(format!("{path}: {e}")))?;
    }
    let model = match (model, &cfg.ann.model) {
        (Some(m), _) => Some(TdnnModel::from_arg(m)?),
        (None, Some(path)) => Some(TdnnModel::read(py, path.into())?.inner),
        (None, None) => None,
    };
    Ok((cfg, model))
}

impl Engine {
    fn engine(&self) -> PyResult<MutexGuard<'_, ins_core::Engine>> {
        self.inner.lock().map_err(|_| EngineError::new_err("engine unusable: an earlier call panicked"))
    }
}

#[pymethods]
impl Engine {
    #[new]
    #[pyo3(signature = (config=None, model=None))]
    pub(crate) fn new(
        py: Python<'_>,
        config: Option<&Config>,
        model: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let (cfg, model) = prepare(py, config, model)?;
        Ok(Engine { inner: Mutex::new(ins_core::tdnn::engine_for(cfg, model).map_err(engine_error)?) })
    }

    /// Feed one sample: ``time`` in s, ``gyroscope`` (deg/s), ``accelerometer`` (g)
    /// and ``magnetometer`` (uT) as 3 numbers each. Returns the ``Output`` of the
    /// sample ``delay`` places earlier, or ``None`` while the look-ahead fills.
    /// A NaN or infinite value raises ``InputError`` and does not step the engine.
    #[pyo3(signature = (time, gyroscope, accelerometer, magnetometer=None, button=None))]
    fn step(
        &self,
        time: f64,
        gyroscope: &Bound<'_, PyAny>,
        accelerometer: &Bound<'_, PyAny>,
        magnetometer: Option<&Bound<'_, PyAny>>,
        button: Option<bool>,
    ) -> PyResult<Option<Output>> {
        let g = arrays::triple("gyroscope", gyroscope)?;
        let a = arrays::triple("accelerometer", accelerometer)?;
        let m = magnetometer.map(|m| arrays::triple("magnetometer", m)).transpose()?;
        let b = button.map(|b| [b]);
        let t = [time];
        let cols = Columns::new(&t, &g, &a, m.as_ref().map(|m| &m[..]), b.as_ref().map(|b| &b[..]))
            .map_err(input_error)?;
        Ok(self.engine()?.step(&cols.sample(0)).map(Output))
    }

    /// Drain the look-ahead delay at the end of a stream: the last outputs, in order.
    fn finish(&self) -> PyResult<Vec<Output>> {
        let mut e = self.engine()?;
        Ok(std::iter::from_fn(|| e.finish()).map(Output).collect())
    }

    /// The smoothed trajectory emitted since the last call, oldest first
    /// (``eskf.smoother.enabled``; empty otherwise): one ``Output`` per output
    /// of ``step``/``finish``, in the same order, with position, velocity and
    /// attitude smoothed over each finished stride. Call it after ``finish`` to
    /// get the end of the stream.
    fn smoothed(&self) -> PyResult<Vec<Output>> {
        let mut e = self.engine()?;
        Ok(std::iter::from_fn(|| e.pop_smoothed()).map(Output).collect())
    }

    /// Run whole arrays through the engine with the GIL released:
    /// ``time`` (N,), ``gyroscope`` (N, 3) deg/s, ``accelerometer`` (N, 3) g,
    /// optional ``magnetometer`` (N, 3) uT (rows of NaN: no reading) and
    /// ``button`` (N,) bool, all float64 except ``button``. C-contiguous arrays
    /// are read in place; others are copied once.
    ///
    /// With ``finish=True`` (the default) the stream ends and every sample gets
    /// its output, exactly as ``ins-cli replay``; with ``finish=False`` the last
    /// ``delay`` outputs come with the next call, so chunks can be fed in turn.
    /// Wrong types, dtypes, shapes and NaN raise ``InputError``.
    #[pyo3(signature = (time, gyroscope, accelerometer, magnetometer=None, button=None, *, finish=true))]
    #[allow(clippy::too_many_arguments)]
    fn process(
        &self,
        py: Python<'_>,
        time: &Bound<'_, PyAny>,
        gyroscope: &Bound<'_, PyAny>,
        accelerometer: &Bound<'_, PyAny>,
        magnetometer: Option<&Bound<'_, PyAny>>,
        button: Option<&Bound<'_, PyAny>>,
        finish: bool,
    ) -> PyResult<Trajectory> {
        // Read and checked here, run with the GIL released.
        let t = array::<f64>("time", time, None, None)?;
        let n = arrays::rows(&t);
        let g = array::<f64>("gyroscope", gyroscope, Some(n), Some(3))?;
        let a = array::<f64>("accelerometer", accelerometer, Some(n), Some(3))?;
        let m = magnetometer.map(|m| array::<f64>("magnetometer", m, Some(n), Some(3))).transpose()?;
        let b = button.map(|b| array::<bool>("button", b, Some(n), None)).transpose()?;
        let (t, g, a) = (c_order(t.as_array()), c_order(g.as_array()), c_order(a.as_array()));
        let m = m.as_ref().map(|m| c_order(m.as_array()));
        let b = b.as_ref().map(|b| c_order(b.as_array()));
        let (traj, stats, delay) = py.detach(|| -> PyResult<_> {
            let cols = Columns::new(flat(&t), flat(&g), flat(&a), m.as_ref().map(flat), b.as_ref().map(flat))
                .map_err(input_error)?;
            let mut e = self.engine()?;
            Ok((batch::process(&mut e, &cols, finish), e.stats(), e.delay()))
        })?;
        Trajectory::new(py, traj, &stats, delay)
    }

    /// ``process`` on the arrays of a ``Recording`` from ``read``.
    #[pyo3(signature = (recording, *, finish=true))]
    pub(crate) fn process_recording(
        &self,
        py: Python<'_>,
        recording: &Recording,
        finish: bool,
    ) -> PyResult<Trajectory> {
        let (t, g, a) =
            (recording.time.bind(py), recording.gyroscope.bind(py), recording.accelerometer.bind(py));
        let m = recording.magnetometer.as_ref().map(|m| m.bind(py).clone().into_any());
        let b = recording.button.as_ref().map(|b| b.bind(py).clone().into_any());
        self.process(py, t.as_any(), g.as_any(), a.as_any(), m.as_ref(), b.as_ref(), finish)
    }

    /// A copy of the configuration in use.
    #[getter]
    fn config(&self) -> PyResult<Config> {
        Ok(Config { inner: self.engine()?.config().clone() })
    }

    /// The engine counters so far, as a dict.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.engine()?.stats();
        stats_dict(py, &s)
    }

    /// The look-ahead delay, samples.
    #[getter]
    fn delay(&self) -> PyResult<usize> {
        Ok(self.engine()?.delay())
    }

    /// The current gyro bias estimate, deg/s.
    #[getter]
    fn gyro_bias(&self) -> PyResult<(f64, f64, f64)> {
        let b = self.engine()?.gyro_bias();
        Ok((b.x, b.y, b.z))
    }

    /// Start a new start-up calibration from the next sample (hold the unit
    /// still); position and velocity are reset.
    fn request_recalibration(&self) -> PyResult<()> {
        self.engine()?.request_recalibration();
        Ok(())
    }

    /// Reset position and velocity to zero at the next sample.
    fn reset_position(&self) -> PyResult<()> {
        self.engine()?.reset_position();
        Ok(())
    }

    /// The stream was interrupted: the next sample starts a fresh calibration.
    fn mark_gap(&self) -> PyResult<()> {
        self.engine()?.mark_gap();
        Ok(())
    }

    fn __repr__(&self) -> PyResult<String> {
        let e = self.engine()?;
        Ok(format!("Engine(mode={:?}, delay={})", e.config().mode.name(), e.delay()))
    }
}

/// One engine output (``Engine.step``): the state after one sample.
/// Vectors are tuples; positions and velocities are in the navigation frame
/// (ENU), the quaternion ``(w, x, y, z)`` rotates body vectors into it.
#[pyclass(module = "ins_py", frozen)]
#[derive(Clone, Copy)]
pub struct Output(pub ins_core::Output);

type V3 = (f64, f64, f64);
fn v3(v: &Vector3<f64>) -> V3 {
    (v.x, v.y, v.z)
}

#[pymethods]
impl Output {
    /// Index of the input sample (0-based).
    #[getter]
    fn index(&self) -> u64 {
        self.0.index
    }
    /// Time of the sample, s.
    #[getter]
    fn time(&self) -> f64 {
        self.0.time_s
    }
    /// Position, ENU, m.
    #[getter]
    fn position(&self) -> V3 {
        v3(&self.0.position_m)
    }
    /// Velocity, ENU, m/s.
    #[getter]
    fn velocity(&self) -> V3 {
        v3(&self.0.velocity_mps)
    }
    /// Attitude quaternion ``(w, x, y, z)``, body to navigation frame.
    #[getter]
    fn quaternion(&self) -> (f64, f64, f64, f64) {
        let q = self.0.attitude.quaternion();
        (q.w, q.i, q.j, q.k)
    }
    /// Roll, pitch, yaw in degrees.
    #[getter]
    fn euler(&self) -> V3 {
        v3(&self.0.euler_deg())
    }
    /// Linear acceleration, ENU, gravity removed, before the KF, m/s².
    #[getter]
    fn acceleration(&self) -> V3 {
        v3(&self.0.acc_nav_mps2)
    }
    /// Linear acceleration integrated (after the KF and zero-velocity update), m/s².
    #[getter]
    fn acceleration_used(&self) -> V3 {
        v3(&self.0.acc_nav_filtered_mps2)
    }
    /// Calibrated angular rate, body frame, deg/s.
    #[getter]
    fn gyroscope(&self) -> V3 {
        v3(&self.0.gyr_dps)
    }
    /// Calibrated specific force, body frame, g.
    #[getter]
    fn accelerometer(&self) -> V3 {
        v3(&self.0.acc_g)
    }
    /// Calibrated, filtered magnetic field, body frame, uT; ``None`` without one.
    #[getter]
    fn magnetometer(&self) -> Option<V3> {
        self.0.mag_ut.as_ref().map(v3)
    }
    /// Final motion state (``True`` = still).
    #[getter]
    fn still(&self) -> bool {
        self.0.still
    }
    /// SillyStatus decision.
    #[getter]
    fn silly_still(&self) -> bool {
        self.0.silly_still
    }
    /// Raw network output; ``None`` without a network.
    #[getter]
    fn nn_raw(&self) -> Option<f64> {
        self.0.nn_raw
    }
    /// Network output after the scalar LKF; ``None`` without a network.
    #[getter]
    fn nn_filtered(&self) -> Option<f64> {
        self.0.nn_filtered
    }
    /// The heading of this sample came from the magnetometer.
    #[getter]
    fn mag_heading_used(&self) -> bool {
        self.0.mag_heading_used
    }
    /// The start-up calibration is still collecting samples.
    #[getter]
    fn calibrating(&self) -> bool {
        self.0.calibrating
    }
    /// The mount that formed the position: ``"hand"`` (the sum of the steps),
    /// ``"foot"`` (the strapdown filter) or ``"undecided"`` (``mount = "auto"``
    /// before its first decision: the filter's position, held while the unit
    /// stands, or the steps' in a walk).
    #[getter]
    fn mount(&self) -> &'static str {
        self.0.carried.name()
    }
    /// The step taken into the position at this sample as ``(time_s,
    /// length_m, heading_deg)`` (heading: azimuth, clockwise from north);
    /// ``None`` without one.
    #[getter]
    fn step(&self) -> Option<(f64, f64, f64)> {
        self.0
            .step
            .map(|s| (s.time_s, s.length_m, ins_core::attitude::azimuth_from_yaw(s.heading_rad).to_degrees()))
    }
    /// A speed bound acted at this sample.
    #[getter]
    fn speed_bounded(&self) -> bool {
        self.0.speed_bounded
    }
    fn __repr__(&self) -> String {
        let p = self.0.position_m;
        format!(
            "Output(index={}, time={:.4}, position=({:.3}, {:.3}, {:.3}), still={})",
            self.0.index,
            self.0.time_s,
            p.x,
            p.y,
            p.z,
            if self.0.still { "True" } else { "False" }
        )
    }
}

/// Every output of a run as numpy arrays, one row per output (``Engine.process``,
/// ``replay``). ``(N, 3)`` matrices are in the navigation frame (ENU) or the body
/// frame as named; optional values are NaN where absent. ``stats`` holds the
/// engine counters after the run. ``to_pandas()`` gives a DataFrame whose first
/// columns are those of ``ins-cli replay --out``.
#[pyclass(module = "ins_py", frozen)]
pub struct Trajectory {
    /// Input sample index (N,), uint64.
    #[pyo3(get)]
    index: Py<PyArray1<u64>>,
    /// Time, s (N,).
    #[pyo3(get)]
    time: Py<PyArray1<f64>>,
    /// Position, ENU, m (N, 3).
    #[pyo3(get)]
    position: Py<PyArray2<f64>>,
    /// Velocity, ENU, m/s (N, 3).
    #[pyo3(get)]
    velocity: Py<PyArray2<f64>>,
    /// Attitude quaternion w x y z, body to ENU (N, 4).
    #[pyo3(get)]
    quaternion: Py<PyArray2<f64>>,
    /// Roll, pitch, yaw, degrees (N, 3).
    #[pyo3(get)]
    euler: Py<PyArray2<f64>>,
    /// Linear acceleration, ENU, before the KF, m/s² (N, 3).
    #[pyo3(get)]
    acceleration: Py<PyArray2<f64>>,
    /// Linear acceleration integrated, m/s² (N, 3).
    #[pyo3(get)]
    acceleration_used: Py<PyArray2<f64>>,
    /// Calibrated angular rate, body, deg/s (N, 3).
    #[pyo3(get)]
    gyroscope: Py<PyArray2<f64>>,
    /// Calibrated specific force, body, g (N, 3).
    #[pyo3(get)]
    accelerometer: Py<PyArray2<f64>>,
    /// Calibrated magnetic field, body, uT; NaN without one (N, 3).
    #[pyo3(get)]
    magnetometer: Py<PyArray2<f64>>,
    /// Final motion state, True = still (N,).
    #[pyo3(get)]
    still: Py<PyArray1<bool>>,
    /// SillyStatus decision (N,).
    #[pyo3(get)]
    silly_still: Py<PyArray1<bool>>,
    /// Start-up calibration collecting (N,).
    #[pyo3(get)]
    calibrating: Py<PyArray1<bool>>,
    /// Heading from the magnetometer (N,).
    #[pyo3(get)]
    mag_heading_used: Py<PyArray1<bool>>,
    /// Raw network output; NaN without a network (N,).
    #[pyo3(get)]
    nn_raw: Py<PyArray1<f64>>,
    /// Filtered network output; NaN without a network (N,).
    #[pyo3(get)]
    nn_filtered: Py<PyArray1<f64>>,
    /// Length of the step taken into the position at each output, m; 0 without one (N,).
    #[pyo3(get)]
    step_length: Py<PyArray1<f64>>,
    /// Its walking direction, azimuth in degrees clockwise from north; NaN without one (N,).
    #[pyo3(get)]
    step_heading: Py<PyArray1<f64>>,
    /// The position came from the steps (hand mount) (N,).
    #[pyo3(get)]
    hand: Py<PyArray1<bool>>,
    /// Engine counters after the run.
    #[pyo3(get)]
    stats: Py<PyDict>,
    /// Look-ahead delay of the engine, samples.
    #[pyo3(get)]
    delay: usize,
    len: usize,
}

impl Trajectory {
    /// Move core columns into numpy arrays.
    pub fn new(py: Python<'_>, t: batch::Trajectory, stats: &EngineStats, delay: usize) -> PyResult<Self> {
        let len = t.len();
        let m = |v: Vec<f64>, cols: usize| arrays::matrix(py, v, cols).map(Bound::unbind);
        Ok(Trajectory {
            index: arrays::vector(py, t.index).unbind(),
            time: arrays::vector(py, t.time).unbind(),
            position: m(t.position, 3)?,
            velocity: m(t.velocity, 3)?,
            quaternion: m(t.quaternion, 4)?,
            euler: m(t.euler_deg, 3)?,
            acceleration: m(t.acc_nav, 3)?,
            acceleration_used: m(t.acc_nav_used, 3)?,
            gyroscope: m(t.gyr_dps, 3)?,
            accelerometer: m(t.acc_g, 3)?,
            magnetometer: m(t.mag_ut, 3)?,
            still: arrays::vector(py, t.still).unbind(),
            silly_still: arrays::vector(py, t.silly_still).unbind(),
            calibrating: arrays::vector(py, t.calibrating).unbind(),
            mag_heading_used: arrays::vector(py, t.mag_heading_used).unbind(),
            nn_raw: arrays::vector(py, t.nn_raw).unbind(),
            nn_filtered: arrays::vector(py, t.nn_filtered).unbind(),
            step_length: arrays::vector(py, t.step_len_m).unbind(),
            step_heading: arrays::vector(py, t.step_heading_deg).unbind(),
            hand: arrays::vector(py, t.hand).unbind(),
            stats: stats_dict(py, stats)?.unbind(),
            delay,
            len,
        })
    }
}

/// Flat column names of ``Trajectory.columns()``: the first twelve are the
/// header of ``ins-cli replay --out`` (ENU).
const MATRIX_COLUMNS: [(&str, [&str; 4]); 9] = [
    ("position", ["pos_e_m", "pos_n_m", "pos_u_m", ""]),
    ("velocity", ["vel_e_mps", "vel_n_mps", "vel_u_mps", ""]),
    ("quaternion", ["q_w", "q_x", "q_y", "q_z"]),
    ("euler", ["roll_deg", "pitch_deg", "yaw_deg", ""]),
    ("acceleration", ["acc_e_mps2", "acc_n_mps2", "acc_u_mps2", ""]),
    ("acceleration_used", ["acc_used_e_mps2", "acc_used_n_mps2", "acc_used_u_mps2", ""]),
    ("gyroscope", ["gyr_x_dps", "gyr_y_dps", "gyr_z_dps", ""]),
    ("accelerometer", ["acc_x_g", "acc_y_g", "acc_z_g", ""]),
    ("magnetometer", ["mag_x_ut", "mag_y_ut", "mag_z_ut", ""]),
];

#[pymethods]
impl Trajectory {
    fn __len__(&self) -> usize {
        self.len
    }

    /// Every value as a flat column: a dict of name to (N,) array (copies), in
    /// the order ``time_s``, ``pos_e_m`` … ``q_z``, ``still`` (the CLI trajectory
    /// CSV), then Euler angles, accelerations, calibrated sensors, flags, network.
    fn columns<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let py = slf.py();
        let this = slf.get();
        let d = PyDict::new(py);
        d.set_item("time_s", this.time.bind(py))?;
        let add = |key: &str, names: &[&str]| -> PyResult<()> {
            let a = slf.getattr(key)?.cast_into::<PyArray2<f64>>()?;
            let ro = a.try_readonly()?;
            for (i, name) in names.iter().enumerate().filter(|(_, n)| !n.is_empty()) {
                d.set_item(*name, arrays::vector(py, ro.as_array().column(i).to_vec()))?;
            }
            Ok(())
        };
        for (key, names) in &MATRIX_COLUMNS[..3] {
            add(key, names)?;
        }
        d.set_item("still", this.still.bind(py))?;
        for (key, names) in &MATRIX_COLUMNS[3..] {
            add(key, names)?;
        }
        d.set_item("silly_still", this.silly_still.bind(py))?;
        d.set_item("calibrating", this.calibrating.bind(py))?;
        d.set_item("mag_heading_used", this.mag_heading_used.bind(py))?;
        d.set_item("nn_raw", this.nn_raw.bind(py))?;
        d.set_item("nn_filtered", this.nn_filtered.bind(py))?;
        d.set_item("step_len_m", this.step_length.bind(py))?;
        d.set_item("step_heading_deg", this.step_heading.bind(py))?;
        d.set_item("hand", this.hand.bind(py))?;
        d.set_item("index", this.index.bind(py))?;
        Ok(d)
    }

    /// A ``pandas.DataFrame`` of ``columns()``; needs pandas (not a dependency).
    fn to_pandas<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let pd = py.import("pandas").map_err(|e| {
            pyo3::exceptions::PyImportError::new_err(format!(
                "Trajectory.to_pandas() needs pandas, which ins-py does not install (pip install pandas): {e}"
            ))
        })?;
        pd.getattr("DataFrame")?.call1((Self::columns(slf)?,))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let p = self.position.bind(py).try_readonly()?;
        let last = p
            .as_array()
            .rows()
            .into_iter()
            .next_back()
            .map(|r| format!("({:.3}, {:.3}, {:.3})", r[0], r[1], r[2]));
        Ok(format!("Trajectory(len={}, final_position={})", self.len, last.unwrap_or_else(|| "None".into())))
    }
}
