"""examples/: the scripts run and write their figures (where matplotlib is installed)."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_compare_modes_writes_figures(tmp_path):
    pytest.importorskip("matplotlib", reason="matplotlib is only needed by the examples")
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "compare_modes.py"), "--out-dir", str(tmp_path)],
        check=True, capture_output=True, text=True,
    ).stdout
    for mode in ("uog", "sillystatus", "zupt"):
        assert f"\n{mode} " in out
    for name in ("modes_trajectory.png", "modes_state.png", "modes_error.png"):
        assert (tmp_path / name).stat().st_size > 10_000
