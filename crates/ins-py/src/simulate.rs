//! `simulate` and `Simulation`: `ins_core::sim::Simulator` as numpy arrays.
//!
//! The simulated lines go through the reader exactly as `ins-cli simulate`
//! writes them and `read` reads the file (`ins_serial::arduino::format_line`,
//! `ins_serial::read_all`), so a `Simulation` equals `read()` of that file.

use crate::arrays;
use crate::config::Config;
use crate::errors::{ConfigError, EngineError, read_error};
use crate::io::{Recording, columns};
use ins_core::sim::{Scenario, ScenarioError, SensorErrors, SimConfig, SimSample, Simulator};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

/// A simulated recording (``simulate``): the ``Recording`` that ``read`` gives
/// for the lines of ``ins-cli simulate`` (physical units, ``time`` from the
/// lines' ``millis``), the lines themselves (``raw``) and the ground truth at
/// each line's accelerometer sampling instant (``truth_*``, ENU from the start,
/// as ``FILE.truth.csv``). ``engine.process(**sim.inputs())`` runs it.
#[pyclass(module = "ins_py", frozen, extends = Recording)]
pub struct Simulation {
    /// The firmware lines as integers (N, 11), int64: magnetometer x y z,
    /// gyroscope x y z, accelerometer x y z (LSB, sensor axes), ``millis``, button.
    #[pyo3(get)]
    raw: Py<PyArray2<i64>>,
    /// True time of each sample from the start of the simulation, s (N,).
    #[pyo3(get)]
    truth_time: Py<PyArray1<f64>>,
    /// True position, ENU, m, relative to the start (N, 3).
    #[pyo3(get)]
    truth_position: Py<PyArray2<f64>>,
    /// True velocity, ENU, m/s (N, 3).
    #[pyo3(get)]
    truth_velocity: Py<PyArray2<f64>>,
    /// True attitude quaternion w x y z, body to ENU (N, 4).
    #[pyo3(get)]
    truth_quaternion: Py<PyArray2<f64>>,
    /// No intentional motion (the walker stands still; the hand may tremble) (N,).
    #[pyo3(get)]
    truth_still: Py<PyArray1<bool>>,
    /// The scenario's name.
    #[pyo3(get)]
    scenario: String,
    /// The seed.
    #[pyo3(get)]
    seed: u64,
    /// Simulated duration, s.
    #[pyo3(get)]
    duration_s: f64,
}

/// The core samples as flat columns: raw (11 per line), time, position,
/// velocity, quaternion, still.
type TruthColumns = (Vec<i64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<bool>);
fn truth_columns(samples: &[SimSample]) -> TruthColumns {
    let mut c: TruthColumns = Default::default();
    for s in samples {
        let (r, t) = (&s.raw, &s.truth);
        c.0.extend(r.mag.iter().chain(&r.gyr).chain(&r.acc).map(|v| i64::from(*v)));
        c.0.push(r.millis.map_or(-1, i64::from));
        c.0.push(r.button.map_or(-1, i64::from));
        c.1.push(t.time_s);
        c.2.extend(t.position.iter());
        c.3.extend(t.velocity.iter());
        let q = t.attitude.quaternion();
        c.4.extend([q.w, q.i, q.j, q.k]);
        c.5.push(t.still);
    }
    c
}

#[pymethods]
impl Simulation {
    fn __repr__(slf: &Bound<'_, Self>) -> String {
        let (this, len) = (slf.get(), slf.as_super().get().len);
        format!(
            "Simulation(scenario={:?}, seed={}, len={len}, duration_s={:.1})",
            this.scenario, this.seed, this.duration_s
        )
    }
}

/// Simulate the thesis device (``ins-cli simulate``: X-NUCLEO-IKS01A1 on an
/// Arduino, ``docs/simulator.md``) in one of the experiments of chapter 8:
/// ``"table"``, ``"hand"``, ``"step-and-stop"``, ``"discontinuous"``,
/// ``"fluent"``, ``"shaking"`` or ``"tumble"``. ``rate_hz`` is the mean line rate, ``seed``
/// fixes every random draw (same seed, same arrays), ``duration_s`` cuts or
/// extends the scenario (``None``: its scripted length), ``errors`` is
/// ``"calibrated"`` (default), ``"datasheet"`` or ``"ideal"``, ``tremor``
/// scales the hand tremor. ``config``'s units convert the raw values (default
/// ``Config()``, as ``read``). Returns a ``Simulation`` (a ``Recording`` with
/// ``raw`` and ``truth_*`` arrays); ``engine.process(**sim.inputs())`` or
/// ``replay(sim)`` runs it. Bad settings raise ``ConfigError``. The GIL is
/// released while it simulates.
#[pyfunction]
#[pyo3(signature = (scenario, *, rate_hz=86.0, seed=1, duration_s=None, errors="calibrated", tremor=1.0, config=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    scenario: &str,
    rate_hz: f64,
    seed: u64,
    duration_s: Option<f64>,
    errors: &str,
    tremor: f64,
    config: Option<&Config>,
) -> PyResult<Py<Simulation>> {
    let scenario: Scenario =
        scenario.parse().map_err(|e: ScenarioError| ConfigError::new_err(e.to_string()))?;
    let errors = match errors {
        "calibrated" => SensorErrors::calibrated(),
        "datasheet" => SensorErrors::datasheet(),
        "ideal" => SensorErrors::IDEAL,
        _ => {
            return Err(ConfigError::new_err(format!(
                "errors: unknown preset {errors:?}; expected calibrated, datasheet or ideal"
            )));
        }
    };
    let mut cfg = SimConfig::new(scenario).with_seed(seed).with_errors(errors);
    cfg.rate_hz = rate_hz;
    cfg.duration_s = duration_s;
    cfg.tremor_scale = tremor;
    cfg.units = config.map(|c| c.inner.units).unwrap_or_default();
    let source = format!("simulate {scenario} --seed {seed}");
    let (rec, truth, duration) = py.detach(|| -> PyResult<_> {
        let sim = Simulator::new(cfg.clone()).map_err(|e| ConfigError::new_err(e.to_string()))?;
        let duration = sim.duration_s();
        let samples: Vec<SimSample> = sim.collect();
        let text: String = samples.iter().map(|s| ins_serial::arduino::format_line(&s.raw)).collect();
        let rec = ins_serial::read_all(text.as_bytes(), source, ins_serial::Format::Arduino, &cfg.units)
            .map_err(read_error)?;
        if rec.len() != samples.len() {
            return Err(EngineError::new_err(format!(
                "simulate: the reader kept {} of {} simulated lines",
                rec.len(),
                samples.len()
            )));
        }
        Ok((columns(rec), truth_columns(&samples), duration))
    })?;
    let (raw, time, position, velocity, quaternion, still) = truth;
    let m = |v: Vec<f64>, cols: usize| arrays::matrix(py, v, cols).map(Bound::unbind);
    let n = time.len();
    let sim = Simulation {
        raw: raw.into_pyarray(py).reshape([n, 11])?.unbind(),
        truth_time: arrays::vector(py, time).unbind(),
        truth_position: m(position, 3)?,
        truth_velocity: m(velocity, 3)?,
        truth_quaternion: m(quaternion, 4)?,
        truth_still: arrays::vector(py, still).unbind(),
        scenario: scenario.name().to_string(),
        seed,
        duration_s: duration,
    };
    Py::new(py, PyClassInitializer::from(Recording::from_core(py, rec)?).add_subclass(sim))
}
