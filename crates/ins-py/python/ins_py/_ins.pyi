"""Type stubs of the native module ``ins_py._ins`` (re-exported by ``ins_py``)."""

from os import PathLike
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal, TypedDict, final

import numpy as np
import numpy.typing as npt

__version__: str

F64 = npt.NDArray[np.float64]
Bool = npt.NDArray[np.bool_]
U64 = npt.NDArray[np.uint64]
I64 = npt.NDArray[np.int64]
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
    """A network model is missing or invalid: the `ann` modes without one, or a model file that cannot be used (the message names the array)."""

class InputError(InsError):
    """Input arrays of the wrong type, dtype or shape, or holding NaN or infinity."""

class CalibrationError(InsError):
    """A calibration file that cannot be used, or data that support no fit."""

class _SensorCalibration(TypedDict):
    method: str
    offset: F64
    matrix: F64
    residual_rms: float | None
    coverage: float | None
    points: int | None

class _MagnetometerCalibration(_SensorCalibration):
    field_ut: float
    field_std_before_ut: float | None
    field_std_after_ut: float | None

class _GyroscopeCalibration(TypedDict):
    bias_dps: F64
    std_dps: F64

class Calibration:
    """``calibration.toml``: corrections ``matrix @ (raw - offset)`` (docs/calibration.md)."""
    @staticmethod
    def load(path: Path) -> Calibration: ...
    @staticmethod
    def from_toml(text: str) -> Calibration: ...
    def to_toml(self) -> str: ...
    def save(self, path: Path) -> None: ...
    @staticmethod
    def estimate(
        time: F64,
        gyroscope: F64,
        accelerometer: F64,
        magnetometer: F64 | None = None,
        *,
        config: Config | None = None,
        field_ut: float | None = None,
        acc_minmax: bool = False,
        mag_minmax: bool = False,
        still_dps: float = 3.0,
        still_s: float = 0.5,
        source: str | None = None,
    ) -> Calibration: ...
    @staticmethod
    def from_recording(
        recording: Recording,
        *,
        config: Config | None = None,
        field_ut: float | None = None,
        acc_minmax: bool = False,
        mag_minmax: bool = False,
        still_dps: float = 3.0,
        still_s: float = 0.5,
    ) -> Calibration: ...
    def apply(
        self, accelerometer: F64 | None = None, magnetometer: F64 | None = None
    ) -> tuple[F64 | None, F64 | None]: ...
    def apply_to(self, config: Config | None = None) -> Config: ...
    @property
    def accelerometer(self) -> _SensorCalibration | None: ...
    @property
    def magnetometer(self) -> _MagnetometerCalibration | None: ...
    @property
    def gyroscope(self) -> _GyroscopeCalibration | None: ...
    @property
    def alignment(self) -> str: ...
    @alignment.setter
    def alignment(self, value: str) -> None: ...
    @property
    def source(self) -> str | None: ...
    @property
    def refusals(self) -> dict[str, str]: ...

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
    def inputs(self) -> dict[str, Any]:
        """The keyword arguments of ``Engine.process``: ``engine.process(**rec.inputs())``."""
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
    @property
    def mount(self) -> str: ...
    @property
    def step(self) -> tuple[float, float, float] | None: ...
    @property
    def speed_bounded(self) -> bool: ...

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
    def step_length(self) -> F64: ...
    @property
    def step_heading(self) -> F64: ...
    @property
    def hand(self) -> Bool: ...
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

    def __init__(self, config: Config | None = None, model: TdnnModel | Path | None = None) -> None:
        """``model`` (else the configuration's ``ann.model``) is the network of the ``ann`` modes."""
    def step(
        self,
        time: float,
        gyroscope: ArrayLike3,
        accelerometer: ArrayLike3,
        magnetometer: ArrayLike3 | None = None,
        button: bool | None = None,
    ) -> Output | None: ...
    def finish(self) -> list[Output]: ...
    def smoothed(self) -> list[Output]: ...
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
    model: TdnnModel | Path | None = None,
    **overrides: Any,
) -> Trajectory:
    """Replay a recording through a new Engine(config, model), as ``ins-cli replay``."""

def evaluate(
    paths: Path | Sequence[Path],
    config: Config | None = None,
    *,
    model: TdnnModel | Path | None = None,
    truth_column: str = "Still vicon",
    truth_axes: Literal["auto", "enu", "neu"] = "auto",
    still_from: str | None = None,
    smoothed: bool = False,
) -> dict[str, Any]:
    """Accuracy on recordings or folders of *_imu.csv + *_truth.csv, as ``ins-cli eval``:
    the dict of its ``--json`` ({"results": [...], "totals": {...}})."""

def armse(
    time: F64,
    position: F64,
    truth_time: F64,
    truth_position: F64,
    truth_axes: Literal["enu", "neu"] = "enu",
) -> dict[str, float]:
    """pyshoe's ARMSE of a track against the truth (heading aligned at 0.8 m), as ``evaluate``."""

def loop_metrics(position: F64) -> dict[str, float]:
    """Closed-loop error and path length of a (N, 3) track."""

def detector_metrics(
    time: F64,
    still: Bool,
    truth_time: F64,
    truth_still: F64,
) -> dict[str, float]:
    """Precision, recall, F1 and false-still share of still decisions against a truth label."""

Channel = Literal[
    "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "gyr_norm", "acc_norm", "acc_dev", "gyr_absmax",
    "mag_x", "mag_y", "mag_z", "mag_norm",
]
TransferName = Literal["tansig", "logsig", "purelin", "hardlims", "softmax"]

@final
class TdnnModel:
    """A trained time-delay neural network, the thesis' motion-state detector."""

    @staticmethod
    def load(path: Path) -> TdnnModel:
        """Read a .npz model file; ModelError names the array when it cannot be used."""
    @staticmethod
    def from_bytes(data: bytes) -> TdnnModel: ...
    def save(self, path: Path) -> None: ...
    def to_bytes(self) -> bytes: ...
    def predict(self, X: F64) -> F64:
        """(N, C) float64 in the order of ``channels`` -> (N, outputs); GIL released."""
    @property
    def channels(self) -> list[Channel]: ...
    @property
    def sample_rate_hz(self) -> float: ...
    @property
    def outputs(self) -> int: ...
    @property
    def hidden(self) -> int: ...
    @property
    def taps(self) -> int: ...
    @property
    def delays(self) -> list[int]: ...
    @property
    def name(self) -> str: ...
    @property
    def score_index(self) -> int: ...
    def __eq__(self, other: object) -> bool: ...

class _Split(TypedDict):
    samples: int
    mse: float
    confusion: list[list[int]]

class _History(TypedDict):
    train_mse: F64
    validation_mse: F64

class _TrainReport(TypedDict):
    epochs: int
    best_epoch: int
    stop: Literal["epochs", "goal", "validation_fails", "min_grad", "cancelled"]
    train: _Split
    validation: _Split
    test: _Split
    history: _History

class _Progress(TypedDict):
    epoch: int
    epochs: int
    train_mse: float
    validation_mse: float
    validation_fails: int

def train(
    recordings: Sequence[tuple[F64, F64] | Mapping[str, F64]],
    *,
    channels: Sequence[Channel] | None = None,
    sample_rate_hz: float | None = None,
    hidden: int | None = None,
    delays: Sequence[int] | None = None,
    hidden_transfer: TransferName | None = None,
    output_transfer: TransferName | None = None,
    division: Literal["random", "block"] | Mapping[str, Sequence[int]] | None = None,
    ratios: tuple[float, float, float] | None = None,
    epochs: int | None = None,
    goal: float | None = None,
    max_fail: int | None = None,
    min_grad: float | None = None,
    learning_rate: float | None = None,
    batch_size: int | None = None,
    seed: int | None = None,
    boundary: float | None = None,
    moving_weight: float | None = None,
    name: str | None = None,
    progress: Callable[[_Progress], bool | None] | None = None,
) -> tuple[TdnnModel, _TrainReport]:
    """Train a TDNN on (inputs, targets) arrays with the trainer of ``ins-cli train``."""

def training_data(
    recording: Recording,
    still: Bool | None = None,
    *,
    config: Config | None = None,
    channels: Sequence[Channel] | None = None,
    rate_hz: float | None = None,
) -> tuple[F64, F64]:
    """(inputs (M, C), targets (M,)) as ins-cli train prepares them: engine-calibrated, resampled, -1 still / +1 moving."""

Scenario = Literal["table", "hand", "step-and-stop", "discontinuous", "fluent", "shaking", "tumble"]

@final
class Simulation(Recording):
    """A simulated recording: read() of the ``ins-cli simulate`` lines, the raw lines and the ground truth."""

    @property
    def raw(self) -> I64:
        """(N, 11): mag x y z, gyr x y z, acc x y z (LSB), millis, button."""
    @property
    def truth_time(self) -> F64: ...
    @property
    def truth_position(self) -> F64:
        """ENU, m, from the start (N, 3)."""
    @property
    def truth_velocity(self) -> F64: ...
    @property
    def truth_quaternion(self) -> F64:
        """w x y z, body to ENU (N, 4)."""
    @property
    def truth_still(self) -> Bool: ...
    @property
    def scenario(self) -> Scenario: ...
    @property
    def seed(self) -> int: ...
    @property
    def duration_s(self) -> float: ...

def simulate(
    scenario: Scenario,
    *,
    rate_hz: float = 86.0,
    seed: int = 1,
    duration_s: float | None = None,
    errors: Literal["calibrated", "datasheet", "ideal"] = "calibrated",
    tremor: float = 1.0,
    config: Config | None = None,
) -> Simulation:
    """Simulate the thesis device in an experiment of chapter 8 (``ins-cli simulate``)."""

