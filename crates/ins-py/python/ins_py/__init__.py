"""ins_py: the ``ins`` inertial-navigation engine for Python and numpy.

Everything runs in the Rust core (``ins-core``, ``ins-serial``); this package
only converts. The main entries:

- ``read(path)`` -> ``Recording`` with ``time`` (N,), ``gyroscope`` (N, 3) deg/s,
  ``accelerometer`` (N, 3) g, ``magnetometer`` (N, 3) uT or None;
- ``Config(**overrides)`` the TOML configuration with the thesis defaults;
- ``Calibration.load(path)`` / ``save(path)`` / ``estimate(...)`` /
  ``from_recording(rec)``: the ``calibration.toml`` of ``ins-cli calibrate``,
  ``apply(...)`` to arrays and ``apply_to(config)`` for the engine;
- ``Engine(config)`` with ``step(...)`` (streaming) and ``process(...)`` (whole
  arrays, GIL released) -> ``Trajectory`` of numpy arrays (``to_pandas()``);
- ``replay(path, ...)`` the one-liner equivalent of ``ins-cli replay``;
- ``evaluate(paths, ...)`` -> the dict of ``ins-cli eval --json`` (pyshoe's
  ARMSE, closed-loop error, detector F1 against the truth, published figures),
  and the metrics alone on any track: ``armse(...)``, ``loop_metrics(...)``,
  ``detector_metrics(...)``;
- ``TdnnModel.load(path)`` the thesis' motion-state network: batch ``predict(X)``,
  ``save``; ``Engine(config, model=m)`` for the ``ann`` modes;
- ``train(recordings, ...)`` -> ``(TdnnModel, report)``, the trainer of ``ins-cli train``;
  ``training_data(recording)`` -> ``(inputs, targets)`` prepared as ``ins-cli train`` does;
- ``simulate(scenario, ...)`` -> ``Simulation``: a simulated ``Recording`` of the
  thesis device with the raw lines and the ground truth (``ins-cli simulate``);
- exceptions: ``InsError`` and its subclasses ``ConfigError``, ``ReadError``
  (``MissingFileError``, also a ``FileNotFoundError``), ``EngineError``,
  ``ModelError``, ``InputError``, ``CalibrationError``.
"""

from ins_py._ins import (
    Calibration,
    CalibrationError,
    Config,
    ConfigError,
    Engine,
    EngineError,
    InputError,
    InsError,
    MissingFileError,
    ModelError,
    Output,
    ReadError,
    Recording,
    Simulation,
    TdnnModel,
    Trajectory,
    __version__,
    armse,
    detector_metrics,
    evaluate,
    loop_metrics,
    read,
    replay,
    simulate,
    train,
    training_data,
)

__all__ = [
    "Calibration",
    "CalibrationError",
    "Config",
    "ConfigError",
    "Engine",
    "EngineError",
    "InputError",
    "InsError",
    "MissingFileError",
    "ModelError",
    "Output",
    "ReadError",
    "Recording",
    "Simulation",
    "TdnnModel",
    "Trajectory",
    "__version__",
    "armse",
    "detector_metrics",
    "evaluate",
    "loop_metrics",
    "read",
    "replay",
    "simulate",
    "train",
    "training_data",
]
