"""ins_py: the ``ins`` inertial-navigation engine for Python and numpy.

Everything runs in the Rust core (``ins-core``, ``ins-serial``); this package
only converts. The main entries:

- ``read(path)`` -> ``Recording`` with ``time`` (N,), ``gyroscope`` (N, 3) deg/s,
  ``accelerometer`` (N, 3) g, ``magnetometer`` (N, 3) uT or None;
- ``Config(**overrides)`` the TOML configuration with the thesis defaults;
- ``Engine(config)`` with ``step(...)`` (streaming) and ``process(...)`` (whole
  arrays, GIL released) -> ``Trajectory`` of numpy arrays (``to_pandas()``);
- ``replay(path, ...)`` the one-liner equivalent of ``ins-cli replay``;
- exceptions: ``InsError`` and its subclasses ``ConfigError``, ``ReadError``
  (``MissingFileError``, also a ``FileNotFoundError``), ``EngineError``,
  ``ModelError``, ``InputError``.
"""

from ins_py._ins import (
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
    Trajectory,
    __version__,
    read,
    replay,
)

__all__ = [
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
    "Trajectory",
    "__version__",
    "read",
    "replay",
]
