"""``ins_py.Calibration``: estimate, read, write and apply ``calibration.toml``
the way ``ins-cli calibrate`` and ``--calibration`` do."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

import ins_py


@pytest.fixture(scope="module")
def tumble() -> ins_py.Simulation:
    """The simulated calibration session: 26 still poses, an uncalibrated board
    (datasheet-sized offsets, scales, misalignment, hard and soft iron)."""
    return ins_py.simulate("tumble", errors="datasheet", seed=2)


@pytest.fixture(scope="module")
def fitted(tumble) -> ins_py.Calibration:
    return ins_py.Calibration.from_recording(tumble)


def still_rows(sim: ins_py.Simulation) -> np.ndarray:
    """Samples well inside the still poses (the truth's still flag, 0.3 s in)."""
    still = np.asarray(sim.truth_still, dtype=bool)
    inner = still.copy()
    k = int(0.3 * 86)
    for s in range(1, k + 1):
        inner[s:] &= still[:-s]
        inner[:-s] &= still[s:]
    return inner


def test_estimate_undoes_the_simulated_errors(tumble, fitted):
    cal = fitted
    assert cal.accelerometer["method"] == "sphere"
    assert cal.magnetometer["method"] == "ellipsoid"
    assert cal.refusals == {}
    assert cal.accelerometer["matrix"].shape == (3, 3) and cal.accelerometer["offset"].shape == (3,)
    rows = still_rows(tumble)
    assert rows.sum() > 3000
    acc, mag = cal.apply(tumble.accelerometer, tumble.magnetometer)
    assert acc.shape == tumble.accelerometer.shape and mag.shape == tumble.magnetometer.shape
    # |f| averaged over each still pose (the hand's tremor averages out) is
    # local gravity, 1.00022 g at the simulated site: the raw board is off by
    # tens of mg, the corrected one by well under one
    edges = np.flatnonzero(np.diff(np.r_[0, rows.astype(int), 0]))
    poses = list(zip(edges[::2], edges[1::2]))
    assert len(poses) >= 26, len(poses)

    def pose_error(x: np.ndarray) -> np.ndarray:
        return np.array([abs(np.linalg.norm(x[a:b].mean(axis=0)) - 1.0) for a, b in poses])

    assert np.median(pose_error(tumble.accelerometer)) > 0.01
    assert pose_error(acc).max() < 1e-3, pose_error(acc)
    # |B| becomes the configured local field with a small spread
    b_raw = np.linalg.norm(tumble.magnetometer, axis=1)
    b = np.linalg.norm(mag, axis=1)
    assert b_raw.std() > 10 * b.std()
    assert abs(b.mean() - ins_py.Config()["calibration.local_field_ut"]) < 0.5
    assert cal.magnetometer["field_std_after_ut"] == pytest.approx(b.std(), rel=1e-6)
    # the gyroscope's still bias (datasheet-sized: several deg/s)
    g = cal.gyroscope
    assert g is not None and np.all(np.abs(g["bias_dps"]) < 30) and np.all(g["std_dps"] < 2)


def test_round_trips_through_the_file(tmp_path, fitted):
    path = tmp_path / "calibration.toml"
    fitted.save(path)
    back = ins_py.Calibration.load(path)
    assert back == fitted
    assert ins_py.Calibration.from_toml(fitted.to_toml()) == fitted
    assert back.alignment == "PXPYPZ"
    assert "Calibration(" in repr(back)


def test_apply_to_and_the_config_file_key_drive_the_engine(tmp_path, tumble, fitted):
    cfg = fitted.apply_to(ins_py.Config(mode="zupt"))
    assert cfg["calibration.acc_offset"] == pytest.approx(list(fitted.accelerometer["offset"]))
    assert cfg["calibration.local_field_ut"] == fitted.magnetometer["field_ut"]
    a = ins_py.Engine(cfg).process_recording(tumble)
    # the same through `calibration.file`, as the command line loads it
    path = tmp_path / "cal.toml"
    fitted.save(path)
    b = ins_py.Engine(ins_py.Config(mode="zupt", calibration={"file": str(path)})).process_recording(tumble)
    np.testing.assert_array_equal(a.quaternion, b.quaternion)
    np.testing.assert_array_equal(a.position, b.position)
    # and it differs from the uncalibrated run
    c = ins_py.Engine(ins_py.Config(mode="zupt")).process_recording(tumble)
    assert not np.array_equal(a.quaternion, c.quaternion)


def test_matches_the_command_line_estimate(tmp_path, shared_data, ins_cli):
    rec_path = shared_data / "fusion_sensor_data.csv"
    out = tmp_path / "cli.toml"
    subprocess.run([str(ins_cli), "calibrate", str(rec_path), "-o", str(out)], check=True, capture_output=True)
    cli = ins_py.Calibration.load(out)
    py = ins_py.Calibration.from_recording(ins_py.read(rec_path))
    # the recording never turns over: no accelerometer fit, said so
    assert cli.accelerometer is None and py.accelerometer is None
    assert "accelerometer" in py.refusals
    for k in ("offset", "matrix"):
        np.testing.assert_allclose(py.magnetometer[k], cli.magnetometer[k], rtol=1e-12, atol=1e-12)
    assert py.magnetometer["field_std_after_ut"] < py.magnetometer["field_std_before_ut"]


def test_errors_name_the_problem(tmp_path, tumble, fitted):
    with pytest.raises(ins_py.MissingFileError):
        ins_py.Calibration.load(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("version = 1\n[accelerometer]\nmethod = 'sphere'\noffset = [0, 0]\n")
    with pytest.raises(ins_py.CalibrationError, match="bad.toml"):
        ins_py.Calibration.load(bad)
    with pytest.raises(ins_py.CalibrationError, match="version 2"):
        ins_py.Calibration.from_toml("version = 2\n")
    # too little data: both sensors refuse, with their reasons
    n = 200
    with pytest.raises(ins_py.CalibrationError, match="nothing could be calibrated.*accelerometer"):
        ins_py.Calibration.estimate(
            tumble.time[:n], tumble.gyroscope[:n], tumble.accelerometer[:n], tumble.magnetometer[:n]
        )
    with pytest.raises(ins_py.InputError, match="accelerometer"):
        ins_py.Calibration.estimate(tumble.time, tumble.gyroscope, tumble.accelerometer[:10])
    acc = tumble.accelerometer.copy()
    acc[5, 1] = np.nan
    with pytest.raises(ins_py.InputError, match="accelerometer"):
        ins_py.Calibration.estimate(tumble.time, tumble.gyroscope, acc)
    with pytest.raises(ins_py.InputError, match="magnetometer"):
        fitted.apply(magnetometer=np.zeros((4, 2)))
    with pytest.raises(ins_py.InputError, match="accelerometer"):
        fitted.apply(accelerometer=acc)
    # a file made for another body alignment is refused, with the fix
    with pytest.raises(ins_py.CalibrationError, match="--align"):
        fitted.apply_to(ins_py.Config(alignment={"body": "PXNYNZ"}))
    with pytest.raises(ins_py.CalibrationError, match="alignment"):
        fitted.alignment = "PXPX"
