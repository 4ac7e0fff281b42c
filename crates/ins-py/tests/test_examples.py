"""examples/: the scripts run and write their figures (where matplotlib is installed)."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def compare_modes(*args):
    return subprocess.run(
        [sys.executable, str(EXAMPLES / "compare_modes.py"), *map(str, args)],
        check=True, capture_output=True, text=True,
    ).stdout


def test_compare_modes_writes_figures(tmp_path):
    pytest.importorskip("matplotlib", reason="matplotlib is only needed by the examples")
    out = compare_modes("--out-dir", tmp_path, "--model", tmp_path / "absent.npz")
    assert "absent.npz (pass --model PATH): skipping the ANN modes ann, ann-sillystatus" in out
    for mode in ("uog", "sillystatus", "zupt"):
        assert f"\n{mode} " in out
    assert "\nann " not in out
    for name in ("modes_trajectory.png", "modes_state.png", "modes_error.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_compare_modes_with_a_model_adds_the_ann_modes(tmp_path, sim_model):
    pytest.importorskip("matplotlib", reason="matplotlib is only needed by the examples")
    sim_model.save(tmp_path / "m.npz")
    out = compare_modes("--out-dir", tmp_path, "--model", tmp_path / "m.npz")
    for mode in ("uog", "sillystatus", "zupt", "ann", "ann-sillystatus"):
        assert f"\n{mode} " in out
    assert (tmp_path / "modes_state.png").stat().st_size > 10_000
