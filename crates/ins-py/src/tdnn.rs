//! `TdnnModel` (wraps `ins_core::tdnn::TdnnModel`: load, save, batch `predict`)
//! and `train` (`ins_core::tdnn::train::train` on numpy arrays).

use crate::arrays::{self, array, c_order, flat};
use crate::config::Config;
use crate::errors::{
    ConfigError, InputError, ModelError, engine_error, input_error, io_error, model_error, train_error,
};
use crate::io::Recording;
use ins_core::batch::{Columns, check_finite};
use ins_core::tdnn::train::{self as core_train, Division, Progress, SplitReport, TrainConfig};
use ins_core::tdnn::{Channel, Transfer};
use numpy::{PyArray2, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};
use std::io::Cursor;
use std::path::PathBuf;
use std::sync::Arc;

/// A trained time-delay neural network, the thesis' motion-state detector
/// (MATLAB ``timedelaynet``; file format in ``docs/model-format.md``).
///
/// ``TdnnModel.load(path)`` reads a ``.npz`` model file (``ModelError`` naming
/// the array when it cannot be used); ``predict(X)`` runs a whole recording of
/// model inputs at once; ``Engine(config, model=m)`` uses it as the detector of
/// the ``ann`` modes. Immutable; one model may serve many engines and threads.
#[pyclass(module = "ins_py", frozen)]
#[derive(Clone)]
pub struct TdnnModel {
    /// The core model, shared with the engines that use it.
    pub inner: Arc<ins_core::tdnn::TdnnModel>,
}

impl TdnnModel {
    fn wrap(m: ins_core::tdnn::TdnnModel) -> Self {
        TdnnModel { inner: Arc::new(m) }
    }

    /// Read a model file (the GIL released).
    pub fn read(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let name = path.display().to_string();
        let file = std::fs::File::open(&path).map_err(|e| io_error("model", &name, e))?;
        py.detach(|| ins_core::tdnn::TdnnModel::from_npz(std::io::BufReader::new(file)))
            .map(Self::wrap)
            .map_err(|e| model_error(&name, e))
    }

    /// A `model=` argument: a `TdnnModel` or the path of a model file.
    pub fn from_arg(obj: &Bound<'_, PyAny>) -> PyResult<Arc<ins_core::tdnn::TdnnModel>> {
        match obj.cast::<TdnnModel>() {
            Ok(m) => Ok(Arc::clone(&m.get().inner)),
            Err(_) => {
                let path = obj.extract::<PathBuf>().map_err(|_| {
                    InputError::new_err("model: expected a TdnnModel or the path of a model file")
                })?;
                Ok(Self::read(obj.py(), path)?.inner)
            }
        }
    }

    fn npz(&self) -> PyResult<Vec<u8>> {
        let mut buf = Cursor::new(Vec::new());
        self.inner.save_npz(&mut buf).map_err(|e| model_error("model", e))?;
        Ok(buf.into_inner())
    }
}

#[pymethods]
impl TdnnModel {
    /// Read a ``.npz`` model file (``docs/model-format.md``; ``numpy.savez`` of
    /// MATLAB's arrays, or ``save``). A file that does not exist raises
    /// ``MissingFileError``; one that is not a valid model raises ``ModelError``
    /// with the core's message, which names the array (``"m.npz: IW: expected
    /// shape (15, 246), found (15, 240)"``).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        Self::read(py, path)
    }

    /// A model from the bytes of a ``.npz`` file (``ModelError`` as ``load``).
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        py.detach(|| ins_core::tdnn::TdnnModel::from_npz(Cursor::new(data)))
            .map(Self::wrap)
            .map_err(|e| model_error("bytes", e))
    }

    /// Write the model file (read back by ``load`` and by ``numpy.load``).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let name = path.display().to_string();
        let err = |e: String| PyOSError::new_err(format!("cannot write model {name}: {e}"));
        let data = self.npz()?;
        std::fs::write(&path, data).map_err(|e| err(e.to_string()))
    }

    /// The model file as bytes (``from_bytes`` reads them back).
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        Ok(PyBytes::new(py, &self.npz()?))
    }

    /// Run the network over a whole recording from a fresh delay line, the GIL
    /// released: ``X`` is ``(N, C)`` float64, the channels of ``channels`` in
    /// that order at ``sample_rate_hz``; returns ``(N, outputs)`` float64. Equals
    /// feeding the samples one by one (the first sample fills the history).
    /// Wrong dtype, shape, NaN or infinity raise ``InputError``.
    #[allow(non_snake_case)]
    fn predict<'py>(&self, py: Python<'py>, X: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (c, k) = (self.inner.channels().len(), self.inner.outputs());
        // a shape error names the columns the model wants, in order
        let x = array::<f64>("X", X, None, Some(c)).map_err(|e| {
            let names: Vec<&str> = self.inner.channels().iter().map(|ch| ch.name()).collect();
            InputError::new_err(format!(
                "{}; the model's {c} channels, X's columns in order: {}",
                e.value(py),
                names.join(", ")
            ))
        })?;
        let n = arrays::rows(&x);
        let x = c_order(x.as_array());
        let model = &self.inner;
        let y = py.detach(|| -> PyResult<Vec<f64>> {
            check_finite("X", flat(&x), c).map_err(input_error)?;
            let mut y = vec![0.0; n * k];
            model.predict_batch(flat(&x), &mut y).map_err(|e| ModelError::new_err(e.to_string()))?;
            Ok(y)
        })?;
        arrays::matrix(py, y, k)
    }

    /// Input channel names, in the column order of ``predict``'s ``X``
    /// (thesis: ``gyr_x gyr_y gyr_z`` deg/s, ``acc_x acc_y acc_z`` g).
    #[getter]
    fn channels(&self) -> Vec<&'static str> {
        self.inner.channels().iter().map(|c| c.name()).collect()
    }

    /// Sample rate of the model's inputs, Hz (the engine resamples to it).
    #[getter]
    fn sample_rate_hz(&self) -> f64 {
        self.inner.sample_rate_hz()
    }

    /// Number of outputs ``K`` (columns of ``predict``).
    #[getter]
    fn outputs(&self) -> usize {
        self.inner.outputs()
    }

    /// Number of hidden neurons.
    #[getter]
    fn hidden(&self) -> usize {
        self.inner.hidden()
    }

    /// Window length in samples: ``max(delays) + 1`` (41 for the thesis' 0:40).
    #[getter]
    fn taps(&self) -> usize {
        self.inner.taps()
    }

    /// Input delays, samples.
    #[getter]
    fn delays(&self) -> Vec<usize> {
        self.inner.spec().input_delays.clone()
    }

    /// The model's name (MATLAB ``net.name``).
    #[getter]
    fn name(&self) -> String {
        self.inner.spec().name.clone()
    }

    /// Index of the output the engine's detector uses as its score.
    #[getter]
    fn score_index(&self) -> usize {
        self.inner.score_index()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<TdnnModel>().is_ok_and(|o| o.get().inner.spec() == self.inner.spec())
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        Ok((py.get_type::<TdnnModel>().getattr("from_bytes")?, (slf.get().to_bytes(py)?,)))
    }

    fn __repr__(&self) -> String {
        let m = &self.inner;
        format!(
            "TdnnModel(name={:?}, channels={}, taps={}, hidden={}, outputs={}, sample_rate_hz={})",
            m.spec().name,
            m.channels().len(),
            m.taps(),
            m.hidden(),
            m.outputs(),
            m.sample_rate_hz()
        )
    }
}

/// Channel names, or the thesis' six.
fn channel_list(channels: Option<Vec<String>>) -> PyResult<Vec<Channel>> {
    match channels {
        Some(names) => names
            .iter()
            .map(|s| s.parse::<Channel>())
            .collect::<Result<_, _>>()
            .map_err(|e| ConfigError::new_err(e.to_string())),
        None => Ok(TrainConfig::default().channels),
    }
}

/// `(inputs (M, C), targets (M,))` as numpy arrays.
type TrainingData<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, numpy::PyArray1<f64>>);

/// Training data from a ``Recording`` exactly as ``ins-cli train`` prepares it:
/// the samples run through an engine for ``config`` (default ``Config()``; in
/// the ``zupt`` mode whatever its mode), so the network learns from the
/// calibrated inputs it sees in operation, then resampled to ``rate_hz``
/// (default 86) on the detector's tick grid. ``still`` is the (N,) bool label,
/// ``True`` = still; by default the thesis' labelling, ``~recording.button``
/// (pressed while moving). Returns ``(inputs, targets)``: ``(M, C)`` in the order
/// of ``channels`` (default the thesis' six) and ``(M,)`` −1 still / +1 moving,
/// ready for ``train([(inputs, targets), ...], channels=..., sample_rate_hz=...)``.
#[pyfunction]
#[pyo3(signature = (recording, still=None, *, config=None, channels=None, rate_hz=None))]
pub fn training_data<'py>(
    py: Python<'py>,
    recording: &Recording,
    still: Option<&Bound<'py, PyAny>>,
    config: Option<&Config>,
    channels: Option<Vec<String>>,
    rate_hz: Option<f64>,
) -> PyResult<TrainingData<'py>> {
    let channels = channel_list(channels)?;
    let rate = rate_hz.unwrap_or(TrainConfig::default().sample_rate_hz);
    let cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
    let n = recording.len;
    let t = array::<f64>("time", recording.time.bind(py).as_any(), Some(n), None)?;
    let g = array::<f64>("gyroscope", recording.gyroscope.bind(py).as_any(), Some(n), Some(3))?;
    let a = array::<f64>("accelerometer", recording.accelerometer.bind(py).as_any(), Some(n), Some(3))?;
    let m = recording
        .magnetometer
        .as_ref()
        .map(|m| array::<f64>("magnetometer", m.bind(py).as_any(), Some(n), Some(3)))
        .transpose()?;
    let b = recording
        .button
        .as_ref()
        .map(|b| array::<bool>("button", b.bind(py).as_any(), Some(n), None))
        .transpose()?;
    let labels = match still {
        Some(s) => {
            array::<bool>("still", s, Some(n), None)?.as_array().iter().copied().collect::<Vec<bool>>()
        }
        None => {
            b.as_ref().map(|b| b.as_array().iter().map(|pressed| !pressed).collect()).ok_or_else(|| {
                InputError::new_err("still: the recording has no button column to label from; pass still=")
            })?
        }
    };
    let (t, g, a) = (c_order(t.as_array()), c_order(g.as_array()), c_order(a.as_array()));
    let m = m.as_ref().map(|m| c_order(m.as_array()));
    let b = b.as_ref().map(|b| c_order(b.as_array()));
    let c = channels.len();
    let (x, y) = py.detach(|| -> PyResult<_> {
        let cols = Columns::new(flat(&t), flat(&g), flat(&a), m.as_ref().map(flat), b.as_ref().map(flat))
            .map_err(input_error)?;
        let samples: Vec<ins_core::Sample> = cols.samples().collect();
        core_train::engine_training_data(&cfg, &samples, &labels, &channels, rate).map_err(engine_error)
    })?;
    if y.is_empty() {
        return Err(InputError::new_err("training_data: no sample to train on"));
    }
    Ok((arrays::matrix(py, x, c)?, arrays::vector(py, y)))
}

/// `ConfigError` for a bad training setting.
fn setting(name: &str, what: impl std::fmt::Display) -> PyErr {
    ConfigError::new_err(format!("{name}: {what}"))
}

fn transfer(name: &str, s: &str) -> PyResult<Transfer> {
    Transfer::from_name(s).ok_or_else(|| {
        setting(
            name,
            format!("unknown transfer function {s:?} (known: tansig, logsig, purelin, hardlims, softmax)"),
        )
    })
}

/// `"random"`, `"block"` or `{"validation": [...], "test": [...]}`.
fn division(obj: &Bound<'_, PyAny>) -> PyResult<Division> {
    if let Ok(s) = obj.extract::<String>() {
        return match s.as_str() {
            "random" => Ok(Division::Random),
            "block" => Ok(Division::Block),
            _ => {
                Err(setting("division", format!("unknown division {s:?}; expected random, block or a dict")))
            }
        };
    }
    let d = obj.cast::<PyDict>().map_err(|_| {
        setting("division", "expected \"random\", \"block\" or {\"validation\": [...], \"test\": [...]}")
    })?;
    for k in d.keys() {
        let k = k.extract::<String>()?;
        if k != "validation" && k != "test" {
            return Err(setting("division", format!("unknown key {k:?}; expected validation, test")));
        }
    }
    let ids = |key: &str| -> PyResult<Vec<usize>> {
        d.get_item(key)?
            .map(|v| v.extract::<Vec<usize>>())
            .transpose()
            .map_err(|_| setting("division", format!("{key}: expected a list of recording indices")))
            .map(Option::unwrap_or_default)
    };
    Ok(Division::Recordings { validation: ids("validation")?, test: ids("test")? })
}

/// `InputError` prefixed with the recording.
fn in_recording(py: Python<'_>, i: usize, e: PyErr) -> PyErr {
    if e.is_instance_of::<InputError>(py) {
        InputError::new_err(format!("recordings[{i}]: {}", e.value(py)))
    } else {
        e
    }
}

/// One `(inputs, targets)` pair (a tuple, list or dict), checked.
type Pair<'py> = (numpy::PyReadonlyArrayDyn<'py, f64>, numpy::PyReadonlyArrayDyn<'py, f64>);
fn pair<'py>(obj: &Bound<'py, PyAny>, c: usize) -> PyResult<Pair<'py>> {
    let missing = || {
        InputError::new_err(
            "expected (inputs, targets): inputs (N, channels) and targets (N,) or (N, K), float64; the labels are missing",
        )
    };
    let (x, t) = if let Ok(d) = obj.cast::<PyDict>() {
        let x = d.get_item("inputs")?.ok_or_else(missing)?;
        (x, d.get_item("targets")?.ok_or_else(missing)?)
    } else if obj.is_instance_of::<PyTuple>() || obj.is_instance_of::<PyList>() {
        if obj.len()? != 2 {
            return Err(missing());
        }
        (obj.get_item(0)?, obj.get_item(1)?)
    } else {
        return Err(missing());
    };
    let x = array::<f64>("inputs", &x, None, Some(c))?;
    let n = arrays::rows(&x);
    let k = t.cast::<PyUntypedArray>().ok().and_then(|a| a.shape().get(1).copied());
    Ok((x, array::<f64>("targets", &t, Some(n), k)?))
}

fn split_dict<'py>(py: Python<'py>, s: &SplitReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("samples", s.samples)?;
    d.set_item("mse", s.mse)?;
    d.set_item("confusion", s.confusion)?;
    Ok(d)
}

fn progress_dict<'py>(py: Python<'py>, p: &Progress) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("epoch", p.epoch)?;
    d.set_item("epochs", p.epochs)?;
    d.set_item("train_mse", p.train_mse)?;
    d.set_item("validation_mse", p.validation_mse)?;
    d.set_item("validation_fails", p.validation_fails)?;
    Ok(d)
}

/// Train a TDNN on labelled recordings with the trainer of ``ins-cli train``
/// (``ins_core::tdnn::train``: mini-batch Adam on the MSE, MATLAB's data
/// division, ``removeconstantrows`` + ``mapminmax``, early stopping on
/// validation failures with the best weights kept). The GIL is released while
/// it trains; Ctrl-C stops it (``KeyboardInterrupt``).
///
/// ``recordings``: a list of ``(inputs, targets)`` pairs (or dicts with those
/// keys), ``inputs`` ``(N, C)`` float64 in the order of ``channels`` at
/// ``sample_rate_hz``, ``targets`` ``(N,)`` or ``(N, K)`` float64 (thesis: −1
/// still, +1 moving). Settings left ``None`` take the core defaults: the
/// thesis' six ``channels`` (``gyr_x … acc_z``), 86 Hz, ``hidden=15``,
/// ``delays=range(41)``, tansig / purelin, ``division="random"`` with
/// ``ratios=(0.7, 0.15, 0.15)`` (``"block"``, or ``{"validation": [i, ...],
/// "test": [j, ...]}`` to hold out whole recordings), ``epochs=1000``,
/// ``goal=0``, ``max_fail=6``, ``min_grad=1e-7``, ``learning_rate=1e-3``,
/// ``batch_size=128``, ``seed=1``, ``boundary=0`` (confusion matrices, and
/// what counts as a "moving" target), ``moving_weight=1`` (weight of the
/// moving samples in the error: above 1 penalises false "still"),
/// ``name="TDNN"``. ``progress(dict)`` is called after every epoch with
/// ``epoch``, ``epochs``, ``train_mse``, ``validation_mse``,
/// ``validation_fails``; returning ``False`` stops training.
///
/// Returns ``(model, report)``; ``report`` holds ``epochs``, ``best_epoch``,
/// ``stop`` (``"epochs"``, ``"goal"``, ``"validation_fails"``, ``"min_grad"``,
/// ``"cancelled"``), ``train`` / ``validation`` / ``test`` dicts of
/// ``samples``, ``mse`` and ``confusion`` (``[[still→still, still→moving],
/// [moving→still, moving→moving]]``, rows the target), and ``history`` with the
/// per-epoch ``train_mse`` and ``validation_mse``. Missing labels, wrong shapes
/// or dtypes and NaN raise ``InputError``; bad settings ``ConfigError``.
#[pyfunction]
#[pyo3(signature = (
    recordings, *, channels=None, sample_rate_hz=None, hidden=None, delays=None,
    hidden_transfer=None, output_transfer=None, division=None, ratios=None, epochs=None,
    goal=None, max_fail=None, min_grad=None, learning_rate=None, batch_size=None, seed=None,
    boundary=None, moving_weight=None, name=None, progress=None,
))]
#[allow(clippy::too_many_arguments)]
pub fn train<'py>(
    py: Python<'py>,
    recordings: &Bound<'py, PyAny>,
    channels: Option<Vec<String>>,
    sample_rate_hz: Option<f64>,
    hidden: Option<usize>,
    delays: Option<Vec<usize>>,
    hidden_transfer: Option<&str>,
    output_transfer: Option<&str>,
    division: Option<&Bound<'py, PyAny>>,
    ratios: Option<[f64; 3]>,
    epochs: Option<usize>,
    goal: Option<f64>,
    max_fail: Option<usize>,
    min_grad: Option<f64>,
    learning_rate: Option<f64>,
    batch_size: Option<usize>,
    seed: Option<u64>,
    boundary: Option<f64>,
    moving_weight: Option<f64>,
    name: Option<String>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(TdnnModel, Bound<'py, PyDict>)> {
    let d = TrainConfig::default();
    let cfg = TrainConfig {
        channels: channel_list(channels)?,
        sample_rate_hz: sample_rate_hz.unwrap_or(d.sample_rate_hz),
        input_delays: delays.unwrap_or(d.input_delays),
        hidden: hidden.unwrap_or(d.hidden),
        hidden_transfer: hidden_transfer
            .map(|s| transfer("hidden_transfer", s))
            .transpose()?
            .unwrap_or(d.hidden_transfer),
        output_transfer: output_transfer
            .map(|s| transfer("output_transfer", s))
            .transpose()?
            .unwrap_or(d.output_transfer),
        division: division.map(self::division).transpose()?.unwrap_or(d.division),
        ratios: ratios.unwrap_or(d.ratios),
        epochs: epochs.unwrap_or(d.epochs),
        goal: goal.unwrap_or(d.goal),
        max_fail: max_fail.unwrap_or(d.max_fail),
        min_grad: min_grad.unwrap_or(d.min_grad),
        learning_rate: learning_rate.unwrap_or(d.learning_rate),
        batch_size: batch_size.unwrap_or(d.batch_size),
        seed: seed.unwrap_or(d.seed),
        boundary: boundary.unwrap_or(d.boundary),
        moving_weight: moving_weight.unwrap_or(d.moving_weight),
        name: name.unwrap_or(d.name),
    };
    let c = cfg.channels.len();
    let pairs = recordings
        .try_iter()
        .map_err(|_| InputError::new_err("recordings: expected a list of (inputs, targets) pairs"))?
        .enumerate()
        .map(|(i, r)| pair(&r?, c).map_err(|e| in_recording(py, i, e)))
        .collect::<PyResult<Vec<_>>>()?;
    let data: Vec<_> = pairs
        .iter()
        .map(|(x, t)| (c_order(x.as_array()), c_order(t.as_array()), t.shape().get(1).copied().unwrap_or(1)))
        .collect();
    let mut history = (Vec::new(), Vec::new());
    let mut failure = None;
    let result = py.detach(|| {
        for (i, (x, t, k)) in data.iter().enumerate() {
            let prefix =
                |e: ins_core::batch::InputError| InputError::new_err(format!("recordings[{i}]: {e}"));
            check_finite("inputs", flat(x), c).map_err(prefix)?;
            check_finite("targets", flat(t), *k).map_err(prefix)?;
        }
        let recs: Vec<core_train::Recording<'_>> = data
            .iter()
            .map(|(x, t, _)| core_train::Recording { inputs: flat(x), targets: flat(t) })
            .collect();
        core_train::train(&recs, &cfg, |p| {
            history.0.push(p.train_mse);
            history.1.push(p.validation_mse);
            Python::attach(|py| {
                let go_on = py.check_signals().and_then(|()| match &progress {
                    Some(cb) => cb
                        .bind(py)
                        .call1((progress_dict(py, p)?,))
                        .and_then(|r| Ok(r.is_none() || r.is_truthy()?)),
                    None => Ok(true),
                });
                go_on.unwrap_or_else(|e| {
                    failure = Some(e);
                    false
                })
            })
        })
        .map_err(train_error)
    });
    if let Some(e) = failure {
        return Err(e);
    }
    let (model, rep) = result?;
    let report = PyDict::new(py);
    report.set_item("epochs", rep.epochs)?;
    report.set_item("best_epoch", rep.best_epoch)?;
    report.set_item("stop", rep.stop.name())?;
    report.set_item("train", split_dict(py, &rep.train)?)?;
    report.set_item("validation", split_dict(py, &rep.validation)?)?;
    report.set_item("test", split_dict(py, &rep.test)?)?;
    let h = PyDict::new(py);
    h.set_item("train_mse", arrays::vector(py, history.0))?;
    h.set_item("validation_mse", arrays::vector(py, history.1))?;
    report.set_item("history", h)?;
    Ok((TdnnModel::wrap(model), report))
}
