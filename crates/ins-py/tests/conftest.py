"""Shared fixtures: the repository, the real recordings in ``../shared/data``
(skipped with a reason when absent, a failure under ``CI=true``), the
``ins-cli`` binary, and small synthetic inputs."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import ins_py

REPO = Path(__file__).resolve().parents[3]
EXCERPT = REPO / "data" / "xio_short_walk_excerpt.csv"
IN_CI = os.environ.get("CI") == "true"


def _need(what: str, found: Path | None) -> Path:
    """Return ``found``, or skip with a visible reason (fail under CI=true)."""
    if found is not None:
        return found
    if IN_CI:
        pytest.fail(f"{what} is missing, and CI=true requires it")
    pytest.skip(f"{what} not found")


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data`` beside the repository root."""
    d = REPO.parent / "shared" / "data"
    return _need(f"{d} (clone without ../shared)", d if d.is_dir() else None)


@pytest.fixture(scope="session")
def ins_cli() -> Path:
    """The ``ins-cli`` binary: ``$INS_CLI``, else ``$CARGO_TARGET_DIR`` or the
    repository's ``target/`` (``cargo test``/``cargo build`` put it there)."""
    if os.environ.get("INS_CLI"):
        return Path(os.environ["INS_CLI"])
    targets = [Path(os.environ["CARGO_TARGET_DIR"])] if os.environ.get("CARGO_TARGET_DIR") else []
    targets.append(REPO / "target")
    # the most recently built one: a release binary left from an older build
    # must not stand in for the debug one `cargo test` just made
    built = [t / p / "ins-cli" for t in targets for p in ("release", "debug")]
    built = [exe for exe in built if exe.is_file()]
    if built:
        return max(built, key=lambda exe: exe.stat().st_mtime)
    found = shutil.which("ins-cli")
    return _need("the ins-cli binary (run `cargo build -p ins-cli` or set INS_CLI)", Path(found) if found else None)


@pytest.fixture(scope="session")
def excerpt() -> ins_py.Recording:
    """The embedded foot-mounted walk excerpt (in the repository, always there)."""
    return ins_py.read(EXCERPT)


def still_then_walk(n: int = 2000, rate: float = 100.0, seed: int = 0):
    """Synthetic arrays: 3 s still, then alternating motion; float64, C order."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    moving = (t > 3.0) & ((t * 2).astype(int) % 2 == 0)
    gyr = rng.normal(0.0, 0.05, (n, 3))
    gyr[moving] += rng.normal(0.0, 60.0, (int(moving.sum()), 3))
    acc = np.tile([0.0, 0.0, 1.0], (n, 1)) + rng.normal(0.0, 0.002, (n, 3))
    acc[moving] += rng.normal(0.0, 0.3, (int(moving.sum()), 3))
    mag = np.tile([20.0, 5.0, -40.0], (n, 1)) + rng.normal(0.0, 0.1, (n, 3))
    return t, gyr, acc, mag


@pytest.fixture()
def walk():
    return still_then_walk()


TDNN_FIXTURES = REPO / "crates" / "ins-core" / "tests" / "fixtures" / "tdnn"


def labelled(n: int = 1200, seed: int = 3):
    """Synthetic training data as in ins-core's trainer test: still = small
    noise around 1 g, moving = a swing; inputs (N, 6) gyr deg/s + acc g, targets
    (N,) -1 still / +1 moving, in stretches of 60 samples."""
    rng = np.random.default_rng(seed)
    i = np.arange(n)
    moving = (i // 60) % 2 == 1
    s = np.sin(i * 0.3)
    a = np.where(moving, 40.0 * s, 0.0)
    x = np.column_stack([
        a + rng.normal(0, 1, n), 0.5 * a + rng.normal(0, 1, n), rng.normal(0, 1, n),
        0.01 * rng.normal(size=n), 0.01 * rng.normal(size=n), 1.0 + 0.3 * s * moving + 0.01 * rng.normal(size=n),
    ])
    return x, np.where(moving, 1.0, -1.0)


def sim_training_pair(sim):
    """(inputs, targets) of a Simulation: the thesis' six channels, labels from the button."""
    return np.column_stack([sim.gyroscope, sim.accelerometer]), np.where(sim.button, 1.0, -1.0)


@pytest.fixture(scope="session")
def sim_model() -> ins_py.TdnnModel:
    """A small detector trained in well under a second on a simulated walk with
    stops (thesis labelling: the button is pressed while moving)."""
    sim = ins_py.simulate("discontinuous", seed=1)
    model, _ = ins_py.train([sim_training_pair(sim)], delays=list(range(0, 21, 2)), hidden=6,
                            epochs=15, learning_rate=3e-3)
    return model
