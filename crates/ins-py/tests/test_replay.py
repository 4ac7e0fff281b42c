"""replay.rs: the one-liner, and equality with `ins-cli replay`."""

import json
import subprocess

import numpy as np
import pytest

import ins_py
from conftest import EXCERPT
from test_io import arduino_lines

# ins-cli writes 6 decimals for time, position, velocity and 8 for the quaternion
TOL = {"time": 5.1e-7, "position": 5.1e-7, "velocity": 5.1e-7, "quaternion": 5.1e-9}


def cli_replay(ins_cli, path, tmp_path, *args):
    out, summary = tmp_path / "traj.csv", tmp_path / "summary.json"
    subprocess.run(
        [str(ins_cli), "replay", str(path), "--out", str(out), "--summary", str(summary), "-q", *args],
        check=True,
    )
    header = out.read_text().splitlines()[0]
    assert header == (
        "time_s,pos_e_m,pos_n_m,pos_u_m,vel_e_mps,vel_n_mps,vel_u_mps,q_w,q_x,q_y,q_z,still,step_len_m,step_heading_deg"
    )
    return np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2), json.loads(summary.read_text())


def assert_same_as_cli(traj, rows, summary):
    assert len(traj) == rows.shape[0] == summary["samples_read"]
    np.testing.assert_allclose(traj.time, rows[:, 0], rtol=0, atol=TOL["time"])
    np.testing.assert_allclose(traj.position, rows[:, 1:4], rtol=0, atol=TOL["position"])
    np.testing.assert_allclose(traj.velocity, rows[:, 4:7], rtol=0, atol=TOL["velocity"])
    np.testing.assert_allclose(traj.quaternion, rows[:, 7:11], rtol=0, atol=TOL["quaternion"])
    np.testing.assert_array_equal(traj.still, rows[:, 11].astype(bool))
    np.testing.assert_allclose(traj.position[-1], summary["navigation"]["final_position_m"], rtol=0, atol=1e-12)
    assert traj.stats["calibrations"] == summary["engine"]["calibrations"]
    assert traj.stats["soft_updates"] == summary["engine"]["soft_updates"]


@pytest.mark.parametrize("recording", ["xio_short_walk.csv", "fusion_sensor_data.csv"])
def test_replay_equals_cli_on_real_recordings(shared_data, ins_cli, tmp_path, recording):
    path = shared_data / recording
    rows, summary = cli_replay(ins_cli, path, tmp_path)
    assert_same_as_cli(ins_py.replay(path), rows, summary)


def test_engine_process_equals_cli(shared_data, ins_cli, tmp_path):
    path = shared_data / "xio_long_walk.csv"
    rows, summary = cli_replay(ins_cli, path, tmp_path, "--mode", "sillystatus")
    rec = ins_py.read(path)
    engine = ins_py.Engine(ins_py.Config(mode="sillystatus"))
    traj = engine.process(
        time=rec.time, gyroscope=rec.gyroscope, accelerometer=rec.accelerometer, magnetometer=rec.magnetometer
    )
    assert_same_as_cli(traj, rows, summary)


def test_replay_equals_cli_on_arduino_lines(ins_cli, tmp_path):
    path = tmp_path / "walk.log"
    path.write_text(arduino_lines(600))
    rows, summary = cli_replay(ins_cli, path, tmp_path, "--mode", "uog")
    assert_same_as_cli(ins_py.replay(path, mode="uog"), rows, summary)


def test_replay_with_alignment_equals_cli(ins_cli, tmp_path):
    rows, summary = cli_replay(ins_cli, EXCERPT, tmp_path, "--align", "PXNYNZ", "--profile", "foot")
    traj = ins_py.replay(EXCERPT, alignment={"body": "PXNYNZ"}, detector={"profile": "foot"})
    assert_same_as_cli(traj, rows, summary)


def test_replay_accepts_a_recording_and_a_config(excerpt):
    cfg = ins_py.Config(mode="uog")
    a = ins_py.replay(excerpt, cfg)
    b = ins_py.replay(EXCERPT, mode="uog")
    np.testing.assert_array_equal(a.position, b.position)
    assert cfg.mode == "uog"
    c = ins_py.replay(EXCERPT, cfg, mode="zupt")
    assert cfg.mode == "uog", "overrides apply to a copy"
    assert not np.array_equal(c.position, a.position)


def test_replay_errors(tmp_path):
    with pytest.raises(ins_py.MissingFileError):
        ins_py.replay(tmp_path / "nope.csv")
    with pytest.raises(ins_py.ModelError):
        ins_py.replay(EXCERPT, mode="ann-sillystatus")
    with pytest.raises(ins_py.ConfigError):
        ins_py.replay(EXCERPT, frobnicate=1)


def test_replay_with_a_model(sim_model, tmp_path):
    sim = ins_py.simulate("step-and-stop", duration_s=20.0, seed=4)
    a = ins_py.replay(sim, mode="ann-sillystatus", model=sim_model, ann={"boundary": -0.7})
    sim_model.save(tmp_path / "m.npz")
    b = ins_py.replay(sim, ins_py.Config(mode="ann-sillystatus", ann={"boundary": -0.7}), model=tmp_path / "m.npz")
    assert np.isfinite(a.nn_raw).all()
    np.testing.assert_array_equal(a.position, b.position)
    with pytest.raises(ins_py.ModelError):
        ins_py.replay(sim, mode="ann")


@pytest.mark.parametrize("mode", ["ann", "ann-sillystatus"])
def test_replay_with_a_model_equals_cli(ins_cli, sim_model, tmp_path, mode):
    model = tmp_path / "m.npz"
    sim_model.save(model)
    rows, summary = cli_replay(ins_cli, EXCERPT, tmp_path, "--mode", mode, "--model", str(model))
    traj = ins_py.replay(EXCERPT, mode=mode, model=ins_py.TdnnModel.load(model))
    assert np.isfinite(traj.nn_raw).all()
    assert_same_as_cli(traj, rows, summary)
