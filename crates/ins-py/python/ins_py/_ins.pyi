"""Type stubs of the native module ``ins_py._ins`` (re-exported by ``ins_py``)."""

from os import PathLike
from typing import Any, Literal, final

import numpy as np
import numpy.typing as npt

__version__: str

F64 = npt.NDArray[np.float64]
Bool = npt.NDArray[np.bool_]
U64 = npt.NDArray[np.uint64]
Path = str | PathLike[str]
Vec3 = tuple[float, float, float]
ArrayLike3 = npt.ArrayLike

class InsError(Exception):
    """Base class of every error raised by ins_py."""

class ConfigError(InsError):
    """A configuration that does not parse, names an unknown field or holds an invalid value."""

class ReadError(InsError):
    """A recording or file that cannot be read (the message starts with the path)."""

class MissingFileError(ReadError, FileNotFoundError):
    """A file that does not exist: both an ins_py.ReadError and a FileNotFoundError."""

class EngineError(InsError):
    """The engine cannot run."""

class ModelError(InsError):
    """A network model is missing or invalid (the `ann` modes need one)."""

class InputError(InsError):
    """Input arrays of the wrong type, dtype or shape, or holding NaN or infinity."""

class Config:
    """The engine configuration (the TOML of ``ins-cli --config``, thesis defaults)."""

    mode: Literal["uog", "sillystatus", "ann", "ann-sillystatus", "zupt"] | str
    def __init__(self, **overrides: Any) -> None: ...
    @staticmethod
    def load(path: Path, **overrides: Any) -> Config: ...
    @staticmethod
    def from_toml(text: str) -> Config: ...
    def to_toml(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    def get(self, key: str, default: Any = None) -> Any: ...
    def set(self, key: str, value: Any) -> None: ...
    def reset(self, key: str) -> None: ...
    def update(self, **overrides: Any) -> None: ...
    def copy(self) -> Config: ...
    def __getitem__(self, key: str) -> Any: ...
    def __setitem__(self, key: str, value: Any) -> None: ...
    def __delitem__(self, key: str) -> None: ...
    def __contains__(self, key: str) -> bool: ...
    def __eq__(self, other: object) -> bool: ...
    def __copy__(self) -> Config: ...
    def __deepcopy__(self, memo: Any) -> Config: ...

@final
class Recording:
    """A recording read by ``read``: samples in physical units as numpy arrays."""

    @property
    def time(self) -> F64:
        """Time, s (N,)."""
    @property
    def gyroscope(self) -> F64:
        """Angular rate, deg/s (N, 3)."""
    @property
    def accelerometer(self) -> F64:
        """Specific force, g (N, 3)."""
    @property
    def magnetometer(self) -> F64 | None:
        """Magnetic field, uT (N, 3), or None when the recording has none."""
    @property
    def button(self) -> Bool | None:
        """Button / label column (N,), or None."""
    @property
    def line(self) -> U64:
        """1-based source line of each sample (N,)."""
    @property
    def source(self) -> str: ...
    @property
    def format(self) -> Literal["arduino", "csv"]: ...
    @property
    def rejected_counts(self) -> dict[str, int]: ...
    @property
    def rejected(self) -> list[tuple[int, str, str]]: ...
    def __len__(self) -> int: ...

def read(path: Path, format: Literal["auto", "arduino", "csv"] = "auto", config: Config | None = None) -> Recording:
    """Read a recording (thesis Arduino lines or a CSV with units in its header)."""

@final
class Output:
    """One engine output (``Engine.step``)."""

    @property
    def index(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def position(self) -> Vec3: ...
    @property
    def velocity(self) -> Vec3: ...
    @property
    def quaternion(self) -> tuple[float, float, float, float]: ...
    @property
    def euler(self) -> Vec3: ...
    @property
    def acceleration(self) -> Vec3: ...
    @property
    def acceleration_used(self) -> Vec3: ...
    @property
    def gyroscope(self) -> Vec3: ...
    @property
    def accelerometer(self) -> Vec3: ...
    @property
    def magnetometer(self) -> Vec3 | None: ...
    @property
    def still(self) -> bool: ...
    @property
    def silly_still(self) -> bool: ...
    @property
    def nn_raw(self) -> float | None: ...
    @property
    def nn_filtered(self) -> float | None: ...
    @property
    def mag_heading_used(self) -> bool: ...
    @property
    def calibrating(self) -> bool: ...

@final
class Trajectory:
    """Every output of a run as numpy arrays, one row per output."""

    @property
    def index(self) -> U64: ...
    @property
    def time(self) -> F64: ...
    @property
    def position(self) -> F64:
        """ENU, m (N, 3)."""
    @property
    def velocity(self) -> F64:
        """ENU, m/s (N, 3)."""
    @property
    def quaternion(self) -> F64:
        """w x y z, body to ENU (N, 4)."""
    @property
    def euler(self) -> F64:
        """Roll, pitch, yaw, degrees (N, 3)."""
    @property
    def acceleration(self) -> F64: ...
    @property
    def acceleration_used(self) -> F64: ...
    @property
    def gyroscope(self) -> F64: ...
    @property
    def accelerometer(self) -> F64: ...
    @property
    def magnetometer(self) -> F64: ...
    @property
    def still(self) -> Bool: ...
    @property
    def silly_still(self) -> Bool: ...
    @property
    def calibrating(self) -> Bool: ...
    @property
    def mag_heading_used(self) -> Bool: ...
    @property
    def nn_raw(self) -> F64: ...
    @property
    def nn_filtered(self) -> F64: ...
    @property
    def stats(self) -> dict[str, int | float | None]: ...
    @property
    def delay(self) -> int: ...
    def __len__(self) -> int: ...
    def columns(self) -> dict[str, npt.NDArray[Any]]: ...
    def to_pandas(self) -> Any:
        """A pandas.DataFrame of columns(); needs pandas (not a dependency)."""

@final
class Engine:
    """The navigation engine: one per stream."""

    def __init__(self, config: Config | None = None) -> None: ...
    def step(
        self,
        time: float,
        gyroscope: ArrayLike3,
        accelerometer: ArrayLike3,
        magnetometer: ArrayLike3 | None = None,
        button: bool | None = None,
    ) -> Output | None: ...
    def finish(self) -> list[Output]: ...
    def process(
        self,
        time: F64,
        gyroscope: F64,
        accelerometer: F64,
        magnetometer: F64 | None = None,
        button: Bool | None = None,
        *,
        finish: bool = True,
    ) -> Trajectory: ...
    def process_recording(self, recording: Recording, *, finish: bool = True) -> Trajectory: ...
    @property
    def config(self) -> Config: ...
    @property
    def stats(self) -> dict[str, int | float | None]: ...
    @property
    def delay(self) -> int: ...
    @property
    def gyro_bias(self) -> Vec3: ...
    def request_recalibration(self) -> None: ...
    def reset_position(self) -> None: ...
    def mark_gap(self) -> None: ...

def replay(
    source: Path | Recording,
    config: Config | None = None,
    *,
    format: Literal["auto", "arduino", "csv"] = "auto",
    **overrides: Any,
) -> Trajectory:
    """Replay a recording through a new Engine(config), as ``ins-cli replay``."""

