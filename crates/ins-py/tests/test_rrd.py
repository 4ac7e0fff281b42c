"""The `.rrd` that `ins-cli replay --rrd` writes, read with the pip `rerun-sdk`
of the SDK version ins-cli is built with (Cargo.lock): its entities, a row for
every frame, and the last position equal to the trajectory CSV's.

Skipped with a reason where the wheel or the `rerun` feature is absent; a
failure under CI=true, where .ci/run installs the wheel and builds ins-cli
with the feature."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import IN_CI, REPO


def sdk_version() -> str:
    lock = (REPO / "Cargo.lock").read_text(encoding="utf-8")
    m = re.search(r'^name = "rerun"\nversion = "([^"]+)"', lock, re.MULTILINE)
    assert m, "Cargo.lock has no rerun package"
    return m.group(1)


def need(what: str) -> None:
    if IN_CI:
        pytest.fail(f"{what}, and CI=true requires it")
    pytest.skip(what)


def test_the_pip_rerun_sdk_reads_every_frame_of_an_rrd(tmp_path: Path, ins_cli: Path) -> None:
    try:
        import pyarrow as pa
        import rerun
        from rerun.experimental import RrdReader
    except ImportError:
        need(f"rerun-sdk=={sdk_version()} is not installed")
    assert rerun.__version__ == sdk_version(), "the pip wheel must match the SDK of Cargo.lock"
    log, out, summary, rrd_path = (tmp_path / n for n in ("walk.log", "traj.csv", "s.json", "walk.rrd"))
    subprocess.run([str(ins_cli), "simulate", "step-and-stop", "--duration", "30", "--out", str(log), "-q"],
                   check=True, capture_output=True)
    r = subprocess.run([str(ins_cli), "replay", str(log), "--rrd", str(rrd_path), "--out", str(out),
                        "--summary", str(summary), "-q"], capture_output=True, text=True)
    if r.returncode != 0 and "--features rerun" in r.stderr:
        need("this ins-cli was built without the rerun feature")
    assert r.returncode == 0, r.stderr
    stats = json.loads(summary.read_text())["sinks"]["rerun"]
    assert stats["dropped_frames"] == 0
    n = json.loads(summary.read_text())["samples_read"]
    assert stats["inputs_logged"] == stats["outputs_logged"] == n

    # rerun 0.36 has no `rerun.dataframe` any more: the recording's chunks
    # are read with `rerun.experimental.RrdReader`, per entity path
    reader = RrdReader(rrd_path)
    assert [s.application_id for s in reader.recordings()] == ["ins"]
    chunks: dict[str, list[pa.RecordBatch]] = {}
    for chunk in reader.stream():
        chunks.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    entities = set(chunks)
    for e in ("/world/imu", "/world/imu/cube", "/world/heading", "/world/trajectory",
              "/plots/raw/acc", "/plots/position", "/plots/velocity", "/plots/euler", "/plots/state/still"):
        assert e in entities, sorted(entities)
    assert not [e for e in entities if e.startswith("/world/trajectory/")], "one trajectory entity"

    def column(entity: str, component: str) -> list:
        """The component's values on `sensor_time`, in time order."""
        rows = [(t, v) for b in chunks[entity] if "sensor_time" in b.schema.names and component in b.schema.names
                for t, v in zip(b.column("sensor_time").cast(pa.int64()).to_pylist(),
                                b.column(component).to_pylist(), strict=True)]
        return [v for _, v in sorted(rows, key=lambda tv: tv[0])]

    # a row for every input and every output frame
    assert len(column("/plots/raw/acc", "Scalars:scalars")) == n
    position = column("/plots/position", "Scalars:scalars")
    assert len(position) == n
    assert len(column("/world/imu", "Transform3D:translation")) == stats["viz_logged"]
    # the last position is the trajectory's, and the trajectory strip ends there
    last = np.loadtxt(out, delimiter=",", skiprows=1)[-1, 1:4]
    np.testing.assert_allclose(position[-1], last, atol=1e-6)
    strip = column("/world/trajectory", "LineStrips3D:strips")[-1][0]
    assert len(strip) == stats["viz_logged"]
    np.testing.assert_allclose(strip[-1], last, atol=1e-4)


def test_the_step_events_of_a_hand_held_walk_are_in_the_rrd(tmp_path: Path, ins_cli: Path) -> None:
    try:
        import pyarrow as pa
        from rerun.experimental import RrdReader
    except ImportError:
        need(f"rerun-sdk=={sdk_version()} is not installed")
    log, out, summary, rrd_path = (tmp_path / n for n in ("fluent.log", "traj.csv", "s.json", "walk.rrd"))
    subprocess.run([str(ins_cli), "simulate", "fluent", "--out", str(log), "-q"], check=True, capture_output=True)
    r = subprocess.run([str(ins_cli), "replay", str(log), "--mount", "hand", "--rrd", str(rrd_path),
                        "--out", str(out), "--summary", str(summary), "-q"], capture_output=True, text=True)
    if r.returncode != 0 and "--features rerun" in r.stderr:
        need("this ins-cli was built without the rerun feature")
    assert r.returncode == 0, r.stderr
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    steps = rows[rows[:, 12] != 0.0]
    assert len(steps) > 20
    assert json.loads(summary.read_text())["sinks"]["rerun"]["steps_logged"] == len(steps)

    chunks: dict[str, list[pa.RecordBatch]] = {}
    for chunk in RrdReader(rrd_path).stream():
        chunks.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    assert "/world/steps" in chunks and "/plots/step_length" in chunks, sorted(chunks)
    # a row per step event: its time and its length (the CSV has 4 decimals)
    rows_t = sorted((t, v) for b in chunks["/plots/step_length"]
                    if "sensor_time" in b.schema.names and "Scalars:scalars" in b.schema.names
                    for t, v in zip(b.column("sensor_time").cast(pa.int64()).to_pylist(),
                                    b.column("Scalars:scalars").to_pylist(), strict=True))
    assert len(rows_t) == len(steps)
    np.testing.assert_allclose([t * 1e-9 for t, _ in rows_t], steps[:, 0], atol=1e-6)
    np.testing.assert_allclose([v[0] for _, v in rows_t], steps[:, 12], atol=1e-4)
    # the last points logged are every step's position after it
    points = [v for b in chunks["/world/steps"] if "Points3D:positions" in b.schema.names
              for v in b.column("Points3D:positions").to_pylist()][-1]
    assert len(points) == len(steps)
    np.testing.assert_allclose(points, steps[:, 1:4], atol=1e-4)
