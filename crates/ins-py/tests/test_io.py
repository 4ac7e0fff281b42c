"""io.rs: read() for every input format of the CLI, as numpy arrays."""

import numpy as np
import pytest

import ins_py
from conftest import EXCERPT


def arduino_lines(n: int = 400) -> str:
    """Thesis firmware lines: mag, gyro, acc in LSB, millis, button."""
    rows = []
    for k in range(n):
        gz = 0 if k < 300 else 2000
        rows.append(f"1000 -2000 3000 10 -20 {gz} 0 0 16393 {10 * k} {int(k % 50 == 0)}")
    return "\n".join(rows) + "\n"


def test_csv_recording(excerpt):
    r = excerpt
    n = len(r)
    assert n > 1000
    assert r.format == "csv"
    assert r.source == str(EXCERPT)
    assert r.time.shape == (n,) and r.time.dtype == np.float64
    assert r.gyroscope.shape == (n, 3) and r.accelerometer.shape == (n, 3)
    assert r.gyroscope.flags.c_contiguous
    assert r.magnetometer is None
    assert r.button is None
    assert np.all(np.diff(r.time) >= 0)
    assert abs(np.linalg.norm(r.accelerometer[:50], axis=1).mean() - 1.0) < 0.05
    assert r.line[0] == 2, "line numbers are 1-based and the header is line 1"
    assert r.rejected_counts == {} and r.rejected == []


def test_csv_with_magnetometer(shared_data):
    r = ins_py.read(shared_data / "fusion_sensor_data.csv")
    assert r.magnetometer is not None and r.magnetometer.shape == (len(r), 3)
    assert 20 < np.linalg.norm(r.magnetometer, axis=1).mean() < 70


def test_arduino_lines_are_converted_to_physical_units(tmp_path):
    p = tmp_path / "walk.log"
    p.write_text(arduino_lines() + "1 2 3\n")
    r = ins_py.read(p)
    assert r.format == "arduino"
    assert len(r) == 400
    np.testing.assert_allclose(r.time[:3], [0.0, 0.01, 0.02])
    np.testing.assert_allclose(r.accelerometer[0], [0.0, 0.0, 16393 * 0.061e-3])
    np.testing.assert_allclose(r.gyroscope[0], [10 * 17.5e-3, -20 * 17.5e-3, 0.0])
    assert r.magnetometer is not None and np.all(np.isfinite(r.magnetometer))
    assert r.button is not None and r.button.dtype == np.bool_ and r.button[0] and not r.button[1]
    assert r.rejected_counts == {"field_count": 1}
    assert r.rejected[0][0] == 401 and r.rejected[0][1] == "field_count"


def test_units_come_from_the_config(tmp_path):
    p = tmp_path / "walk.log"
    p.write_text(arduino_lines(10))
    cfg = ins_py.Config(units={"acc_g_per_lsb": 1e-4})
    r = ins_py.read(p, format="arduino", config=cfg)
    assert r.accelerometer[0, 2] == pytest.approx(1.6393)


def test_forced_format_and_bad_format_name(tmp_path):
    with pytest.raises(ins_py.InputError, match="unknown input format"):
        ins_py.read(EXCERPT, format="rosbag")
    with pytest.raises(ins_py.ReadError, match="no valid sample"):
        ins_py.read(EXCERPT, format="arduino")


def test_empty_and_headerless_files(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(ins_py.ReadError, match="empty.csv"):
        ins_py.read(empty)
    bad = tmp_path / "bad.csv"
    bad.write_text("Time (s),Foo\n1,2\n")
    with pytest.raises(ins_py.ReadError, match=r"bad\.csv: line 1"):
        ins_py.read(bad)


def test_read_accepts_str_and_pathlike():
    assert len(ins_py.read(str(EXCERPT))) == len(ins_py.read(EXCERPT))
