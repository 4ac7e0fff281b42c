"""simulate.rs: simulate / Simulation: deterministic, the read() of `ins-cli
simulate`'s file, and the engine tracks its ground truth."""

import subprocess

import numpy as np
import pytest

import ins_py

TRUTH = ["truth_time", "truth_position", "truth_velocity", "truth_quaternion", "truth_still"]
SAMPLES = ["time", "gyroscope", "accelerometer", "magnetometer", "button"]


def test_shapes_dtypes_and_recording_fields():
    sim = ins_py.simulate("step-and-stop", duration_s=10.0)
    n = len(sim)
    assert isinstance(sim, ins_py.Recording) and 840 <= n <= 880, "about 86 Hz for 10 s"
    assert sim.time.shape == (n,) and sim.time[0] == 0.0
    for name in ("gyroscope", "accelerometer", "magnetometer"):
        assert getattr(sim, name).shape == (n, 3) and getattr(sim, name).dtype == np.float64
    assert sim.button.dtype == np.bool_ and sim.raw.shape == (n, 11) and sim.raw.dtype == np.int64
    assert sim.truth_position.shape == sim.truth_velocity.shape == (n, 3)
    assert sim.truth_quaternion.shape == (n, 4) and sim.truth_still.dtype == np.bool_
    np.testing.assert_allclose(np.linalg.norm(sim.truth_quaternion, axis=1), 1.0, atol=1e-12)
    assert sim.format == "arduino" and sim.rejected_counts == {} and sim.rejected == []
    np.testing.assert_array_equal(sim.line, np.arange(1, n + 1))
    assert (sim.scenario, sim.seed, sim.duration_s) == ("step-and-stop", 1, 10.0)
    assert repr(sim) == f'Simulation(scenario="step-and-stop", seed=1, len={n}, duration_s=10.0)'
    # still for the first 5 s, then the first step (button pressed while moving)
    assert sim.truth_still[sim.truth_time < 5.0].all() and not sim.truth_still.all()
    np.testing.assert_array_equal(sim.button, sim.raw[:, 10] == 1)
    assert not sim.button[sim.truth_still].any()


def test_physical_units_are_the_raw_lines_converted():
    sim = ins_py.simulate("hand", duration_s=3.0)
    np.testing.assert_allclose(sim.gyroscope, sim.raw[:, 3:6] * 17.5e-3, rtol=1e-12)
    np.testing.assert_allclose(sim.accelerometer, sim.raw[:, 6:9] * 0.061e-3, rtol=1e-12)
    np.testing.assert_allclose(sim.time, (sim.raw[:, 9] - sim.raw[0, 9]) / 1000.0, rtol=0, atol=1e-12)
    assert abs(np.linalg.norm(sim.accelerometer, axis=1).mean() - 1.0) < 0.01
    assert 20 < np.linalg.norm(sim.magnetometer, axis=1).mean() < 70, "Earth's field, uT"
    assert np.all(np.abs(sim.truth_time - sim.time) < 0.01), "millis is the loop's, truth the sampling instant"


def test_deterministic_for_a_seed():
    a = ins_py.simulate("discontinuous", seed=5, duration_s=15.0)
    b = ins_py.simulate("discontinuous", seed=5, duration_s=15.0)
    c = ins_py.simulate("discontinuous", seed=6, duration_s=15.0)
    for name in SAMPLES + TRUTH + ["raw"]:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert not np.array_equal(a.gyroscope[:100], c.gyroscope[:100])


def test_settings():
    assert len(ins_py.simulate("table", rate_hz=50.0, duration_s=10.0)) in range(495, 506)
    ideal = ins_py.simulate("table", errors="ideal", duration_s=2.0)
    assert np.ptp(ideal.raw[:, 6:9], axis=0).max() <= 2, "ideal sensors: only quantisation"
    calm = ins_py.simulate("hand", tremor=0.0, errors="ideal", duration_s=2.0)
    shaky = ins_py.simulate("hand", tremor=5.0, errors="ideal", duration_s=2.0)
    assert np.abs(calm.gyroscope).max() < np.abs(shaky.gyroscope).max()
    rec = ins_py.simulate("table", duration_s=1.0, config=ins_py.Config(units={"gyr_dps_per_lsb": 0.035}))
    np.testing.assert_allclose(rec.gyroscope, rec.raw[:, 3:6] * 0.035, rtol=1e-12)
    with pytest.raises(ins_py.ConfigError, match="unknown scenario \"walk\""):
        ins_py.simulate("walk")
    with pytest.raises(ins_py.ConfigError, match="rate_hz"):
        ins_py.simulate("table", rate_hz=0.0)
    with pytest.raises(ins_py.ConfigError, match="duration_s"):
        ins_py.simulate("table", duration_s=-1.0)
    with pytest.raises(ins_py.ConfigError, match="errors: unknown preset"):
        ins_py.simulate("table", errors="perfect")


def test_equals_reading_the_file_of_ins_cli_simulate(ins_cli, tmp_path):
    out = tmp_path / "sim.log"
    subprocess.run([str(ins_cli), "simulate", "shaking", "--seed", "3", "--duration", "12", "-o", str(out), "-q"],
                   check=True)
    sim = ins_py.simulate("shaking", seed=3, duration_s=12.0)
    rec = ins_py.read(out)
    assert len(rec) == len(sim)
    for name in SAMPLES:
        np.testing.assert_array_equal(getattr(sim, name), getattr(rec, name), err_msg=name)
    lines = np.loadtxt(out, dtype=np.int64)
    np.testing.assert_array_equal(sim.raw, lines)
    truth = np.loadtxt(f"{out}.truth.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(sim.truth_time, truth[:, 0], atol=5.1e-7)
    np.testing.assert_array_equal(sim.raw[:, 9], truth[:, 1])
    np.testing.assert_allclose(sim.truth_position, truth[:, 2:5], atol=5.1e-7)
    np.testing.assert_allclose(sim.truth_velocity, truth[:, 5:8], atol=5.1e-7)
    np.testing.assert_allclose(sim.truth_quaternion, truth[:, 8:12], atol=5.1e-9)
    np.testing.assert_array_equal(sim.truth_still, truth[:, 12] == 1)


def horizontal_error(traj, sim):
    return np.hypot(*(traj.position[:, :2] - sim.truth_position[:, :2]).T)


def test_engine_process_tracks_the_truth():
    sim = ins_py.simulate("discontinuous", seed=1)
    traj = ins_py.Engine(ins_py.Config(mode="zupt")).process(**sim.inputs())
    assert len(traj) == len(sim)
    err = horizontal_error(traj, sim)
    assert err[-1] < 1.0, f"final error {err[-1]:.3f} m (docs/simulator.md: 0.16 m)"
    assert err.max() < 2.0, f"largest error {err.max():.2f} m over a {np.ptp(sim.truth_position[:, 1]):.1f} m walk"
    assert (traj.still == sim.truth_still).mean() > 0.9
    # still on the table: no drift with SillyStatus; replay(sim) is the same run
    table = ins_py.simulate("table", duration_s=30.0)
    t = ins_py.replay(table, mode="sillystatus")
    assert horizontal_error(t, table).max() < 0.01
    again = ins_py.Engine(ins_py.Config(mode="sillystatus")).process_recording(table)
    np.testing.assert_array_equal(t.position, again.position)
