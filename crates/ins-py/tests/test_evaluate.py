"""evaluation.rs: `evaluate` equals `ins-cli eval --json`; the metric functions
equal the figures `evaluate` reports."""

import json
import subprocess

import numpy as np
import pytest

import ins_py
from conftest import EXCERPT

# three pyshoe trials of different gaits (walking, running, slow)
TRIALS = ["2017-11-22-11-22-03", "2017-11-27-11-14-03", "2018-02-22-10-10-56"]


@pytest.fixture()
def pyshoe_trials(shared_data, tmp_path):
    """A folder with three pyshoe trials and the published figures, as links."""
    src = shared_data / "pyshoe_vicon"
    d = tmp_path / "trials"
    d.mkdir()
    for name in TRIALS:
        for kind in ("imu", "truth"):
            (d / f"{name}_{kind}.csv").symlink_to(src / f"{name}_{kind}.csv")
    (d / "pyshoe_published_errors.json").symlink_to(src / "pyshoe_published_errors.json")
    return d


def cli_eval(ins_cli, tmp_path, *args):
    out = tmp_path / "eval.json"
    subprocess.run([str(ins_cli), "eval", *map(str, args), "--json", str(out)], check=True, capture_output=True)
    return json.loads(out.read_text())


def test_evaluate_equals_cli_on_pyshoe_trials(ins_cli, pyshoe_trials, tmp_path):
    ours = ins_py.evaluate(pyshoe_trials)
    assert ours == cli_eval(ins_cli, tmp_path, pyshoe_trials)
    assert [r["name"] for r in ours["results"]] == TRIALS
    assert ours["totals"]["recordings"] == 3
    r = ours["results"][0]
    assert r["truth_axes"] == "neu" and r["published"]["shoe_armse_2d_m"] == 0.032
    assert 0.0 < r["armse"]["armse_2d_m"] < 0.5
    # the reference labels drive the filter: the same as --still-from
    labelled = ins_py.evaluate(pyshoe_trials, still_from="Still shoe", truth_column="Still shoe")
    assert labelled == cli_eval(ins_cli, tmp_path, pyshoe_trials, "--still-from", "Still shoe",
                                "--truth-column", "Still shoe")
    assert all(r["detector"]["f1"] == 1.0 for r in labelled["results"])


def test_evaluate_equals_cli_with_a_config_and_without_truth(ins_cli, tmp_path):
    cfg = ins_py.Config(mode="zupt")
    toml = tmp_path / "zupt.toml"
    toml.write_text('mode = "zupt"\n')
    ours = ins_py.evaluate([EXCERPT], cfg)
    assert ours == cli_eval(ins_cli, tmp_path, EXCERPT, "--config", toml)
    r = ours["results"][0]
    assert r["armse"] is None and r["detector"] is None and r["published"] is None
    assert r["loop_"]["path_length_2d_m"] > 1.0
    assert ours != ins_py.evaluate(EXCERPT), "the config had no effect"


def test_metric_functions_equal_evaluate(shared_data, pyshoe_trials):
    name = TRIALS[2]
    report = ins_py.evaluate(pyshoe_trials / f"{name}_imu.csv")
    r = report["results"][0]
    traj = ins_py.replay(pyshoe_trials / f"{name}_imu.csv")
    truth = np.genfromtxt(pyshoe_trials / f"{name}_truth.csv", delimiter=",", names=True)
    tt = truth["Time_s"]
    tp = np.column_stack([truth["X_m"], truth["Y_m"], truth["Z_m"]])
    a = ins_py.armse(traj.time, traj.position, tt, tp, truth_axes="neu")
    assert a.keys() == r["armse"].keys()
    for k, v in r["armse"].items():
        assert a[k] == pytest.approx(v, abs=1e-12), k
    # the one-sample heading alignment against the least-squares heading
    assert a["armse_2d_fitted_heading_m"] <= a["armse_2d_m"]
    assert -180.0 < a["alignment_rotation_deg"] <= 180.0
    assert ins_py.loop_metrics(traj.position) == pytest.approx(r["loop_"], abs=1e-12)
    d = ins_py.detector_metrics(traj.time, traj.still, tt, truth["Still_vicon"])
    assert d == pytest.approx(r["detector"], abs=1e-12)


def test_metric_functions_on_known_tracks():
    t = np.arange(5.0)
    square = np.array([[0, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0], [0.1, 0, 0.2]], dtype=float)
    m = ins_py.loop_metrics(square)
    assert m["loop_error_2d_m"] == pytest.approx(0.1)
    assert m["path_length_2d_m"] == pytest.approx(12.0 + np.hypot(0.1, 4.0))
    # a walk along a 4 m square, 1 cm per sample, and a copy turned by 30
    # degrees: the copy aligns exactly
    s4 = np.arange(0.0, 4.0, 0.01)
    z = np.zeros_like(s4)
    walk = np.vstack([np.column_stack(c) for c in
                      [(s4, z, z), (4 + z, s4, z), (4 - s4, 4 + z, z), (z, 4 - s4, z)]])
    tw = np.arange(len(walk)) * 0.01
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    turned = walk @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
    a = ins_py.armse(tw, turned, tw, walk)
    assert a["armse_2d_m"] == pytest.approx(0.0, abs=1e-12)
    assert a["alignment_rotation_deg"] == pytest.approx(-30.0)
    d = ins_py.detector_metrics(t, np.array([True, True, False, False, True]), t, np.array([1.0, 0, 1, 0, 1]))
    assert d["precision"] == pytest.approx(2 / 3) and d["recall"] == pytest.approx(2 / 3)


def test_evaluate_errors(tmp_path):
    with pytest.raises(ins_py.MissingFileError):
        ins_py.evaluate(tmp_path / "nope_imu.csv")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ins_py.InputError, match="no recording found"):
        ins_py.evaluate(empty)
    with pytest.raises(ins_py.InputError, match="has no truth file"):
        ins_py.evaluate(EXCERPT, still_from="Still shoe")
    with pytest.raises(ins_py.InputError, match="truth_axes"):
        ins_py.evaluate(EXCERPT, truth_axes="nue")
    with pytest.raises(ins_py.ModelError):
        ins_py.evaluate(EXCERPT, ins_py.Config(mode="ann"))
    with pytest.raises(ins_py.InputError, match="position"):
        ins_py.armse(np.arange(3.0), np.zeros((3, 2)), np.arange(3.0), np.zeros((3, 3)))
    with pytest.raises(ins_py.InputError, match="paths"):
        ins_py.evaluate(3)
