"""engine.rs: Engine.step / process / finish, Output, Trajectory, threads."""

import os
import sys
import threading
import time

import numpy as np
import pytest

import ins_py
from conftest import still_then_walk

VECTORS = ["position", "velocity", "euler", "acceleration", "acceleration_used", "gyroscope", "accelerometer", "magnetometer"]
FLAGS = ["still", "silly_still", "calibrating", "mag_heading_used"]


def process(engine, t, g, a, m=None, **kw):
    return engine.process(time=t, gyroscope=g, accelerometer=a, magnetometer=m, **kw)


def test_process_returns_every_output_as_arrays(walk):
    t, g, a, m = walk
    traj = process(ins_py.Engine(), t, g, a, m)
    n = len(t)
    assert len(traj) == n
    np.testing.assert_array_equal(traj.index, np.arange(n))
    np.testing.assert_array_equal(traj.time, t)
    for name in VECTORS:
        arr = getattr(traj, name)
        assert arr.shape == (n, 3) and arr.dtype == np.float64, name
    assert traj.quaternion.shape == (n, 4)
    np.testing.assert_allclose(np.linalg.norm(traj.quaternion, axis=1), 1.0, atol=1e-12)
    for name in FLAGS:
        assert getattr(traj, name).dtype == np.bool_, name
    assert traj.calibrating[0] and not traj.calibrating[-1]
    assert traj.still[:200].all(), "3 s still at the start"
    assert 0.1 < traj.silly_still.mean() < 0.95
    assert np.isnan(traj.nn_raw).all() and np.isnan(traj.nn_filtered).all(), "no network without a model"
    assert traj.stats["samples_in"] == n and traj.stats["calibrations"] == 1
    assert traj.delay == 4
    assert "Trajectory(len=2000" in repr(traj)


def test_euler_angles_match_the_quaternion(walk):
    traj = process(ins_py.Engine(), *walk)
    w, x, y, z = traj.quaternion.T
    roll = np.degrees(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))
    pitch = np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1)))
    yaw = np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    np.testing.assert_allclose(traj.euler, np.column_stack([roll, pitch, yaw]), atol=1e-6)


def test_step_streaming_equals_process(walk):
    t, g, a, m = walk
    batch = process(ins_py.Engine(), t, g, a, m)
    e = ins_py.Engine()
    outs = [o for k in range(len(t)) if (o := e.step(t[k], g[k], a[k], m[k])) is not None]
    assert len(outs) == len(t) - e.delay
    outs += e.finish()
    assert e.finish() == []
    assert [o.index for o in outs] == list(range(len(t)))
    np.testing.assert_array_equal(np.array([o.position for o in outs]), batch.position)
    np.testing.assert_array_equal(np.array([o.quaternion for o in outs]), batch.quaternion)
    np.testing.assert_array_equal(np.array([o.euler for o in outs]), batch.euler)
    np.testing.assert_array_equal(np.array([o.still for o in outs]), batch.still)
    o = outs[-1]
    assert o.magnetometer is not None and o.nn_raw is None and o.time == t[-1]
    assert len(o.velocity) == len(o.acceleration) == len(o.gyroscope) == len(o.accelerometer) == 3
    assert isinstance(o.silly_still, bool) and isinstance(o.calibrating, bool) and isinstance(o.mag_heading_used, bool)
    assert repr(o).startswith(f"Output(index={len(t) - 1}")
    assert e.step(0.0, [0, 0, 0], (0, 0, 1.0)) is None or True  # accepts lists and tuples


def test_chunked_process_equals_one_call(walk):
    t, g, a, m = walk
    whole = process(ins_py.Engine(), t, g, a, m)
    e = ins_py.Engine()
    parts = [process(e, t[s], g[s], a[s], m[s], finish=False) for s in (slice(0, 700), slice(700, 1500))]
    parts.append(process(e, t[1500:], g[1500:], a[1500:], m[1500:]))
    assert len(parts[0]) == 700 - e.delay
    np.testing.assert_array_equal(np.concatenate([p.position for p in parts]), whole.position)


def test_non_contiguous_inputs_give_the_same_result(walk):
    t, g, a, m = walk
    ref = process(ins_py.Engine(), t, g, a, m)
    wide = np.hstack([g, a, m])  # columns of a wider table: strided views
    fortran = np.asfortranarray(a)
    out = process(ins_py.Engine(), t, wide[:, 0:3], fortran, wide[:, 6:9])
    np.testing.assert_array_equal(out.position, ref.position)


def test_magnetometer_rows_of_nan_mean_no_reading(walk):
    t, g, a, m = walk
    m = m.copy()
    m[100:200] = np.nan
    traj = process(ins_py.Engine(), t, g, a, m)
    assert np.isnan(traj.magnetometer[100:200]).all()
    assert np.isfinite(traj.magnetometer[300:]).all()


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda t, g, a: (t, g[:, :2], a), r"gyroscope: expected shape \(2000, 3\), got \[2000, 2\]"),
        (lambda t, g, a: (t, g, a[:-1]), r"accelerometer: expected shape \(2000, 3\), got \[1999, 3\]"),
        (lambda t, g, a: (t[:, None], g, a), r"time: expected shape \(N,\), got \[2000, 1\]"),
        (lambda t, g, a: (t, g.ravel(), a), r"gyroscope: expected shape \(2000, 3\), got \[6000\]"),
        (lambda t, g, a: (t, g.astype(np.float32), a), r"gyroscope: expected dtype float64, got float32"),
        (lambda t, g, a: (t, g, a.astype(np.int64)), r"accelerometer: expected dtype float64, got int64"),
        (lambda t, g, a: (list(t), g, a), r"time: expected a numpy array of dtype float64, got list"),
        (lambda t, g, a: (t, g, a.astype(object)), r"accelerometer: expected dtype float64, got object"),
    ],
)
def test_wrong_shapes_and_dtypes_raise_input_error(walk, change, match):
    t, g, a, _ = walk
    with pytest.raises(ins_py.InputError, match=match):
        process(ins_py.Engine(), *change(t, g, a))


def test_nan_and_infinity_raise_input_error_naming_the_row(walk):
    t, g, a, m = walk
    e = ins_py.Engine()
    g = g.copy()
    g[17, 1] = np.nan
    with pytest.raises(ins_py.InputError, match=r"gyroscope: row 17 holds a non-finite value \(NaN\)"):
        process(e, t, g, a)
    t = t.copy()
    t[5] = np.inf
    with pytest.raises(ins_py.InputError, match=r"time: row 5"):
        process(e, t, a, a)
    m = m.copy()
    m[3, 0] = np.nan
    with pytest.raises(ins_py.InputError, match=r"magnetometer: row 3"):
        process(e, np.zeros_like(t), a, a, m)
    with pytest.raises(ins_py.InputError, match="button"):
        e.process(time=np.zeros_like(t), gyroscope=a, accelerometer=a, button=np.zeros(3, dtype=bool))
    assert e.stats["samples_in"] == 0, "a rejected batch does not step the engine"


def test_step_rejects_bad_samples():
    e = ins_py.Engine()
    with pytest.raises(ins_py.InputError, match="gyroscope: expected 3 numbers"):
        e.step(0.0, [0.0, 0.0], [0.0, 0.0, 1.0])
    with pytest.raises(ins_py.InputError, match="accelerometer: row 0"):
        e.step(0.0, [0.0, 0.0, 0.0], [np.nan, 0.0, 1.0])
    with pytest.raises(ins_py.InputError, match="magnetometer"):
        e.step(0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "abc")
    assert e.stats["samples_in"] == 0


def test_engine_controls_and_properties(walk):
    t, g, a, m = walk
    e = ins_py.Engine(ins_py.Config(mode="sillystatus", detector={"lookahead": 2}))
    assert e.config.mode == "sillystatus" and e.delay == 2
    assert repr(e) == 'Engine(mode="sillystatus", delay=2)'
    process(e, t[:1000], g[:1000], a[:1000], finish=False)
    assert len(e.gyro_bias) == 3
    e.reset_position()
    e.request_recalibration()
    e.mark_gap()
    after = process(e, t[1000:], g[1000:], a[1000:])
    assert after.calibrating[2:10].all(), "a recalibration starts after the request"
    assert e.stats["samples_in"] == len(t)


def test_columns_and_to_pandas(walk):
    traj = process(ins_py.Engine(), *walk)
    cols = traj.columns()
    assert list(cols)[:12] == "time_s,pos_e_m,pos_n_m,pos_u_m,vel_e_mps,vel_n_mps,vel_u_mps,q_w,q_x,q_y,q_z,still".split(",")
    assert {"roll_deg", "yaw_deg", "mag_z_ut", "nn_filtered", "silly_still", "index"} <= set(cols)
    np.testing.assert_array_equal(cols["pos_n_m"], traj.position[:, 1])
    pd = pytest.importorskip("pandas", reason="pandas is optional; to_pandas() is tested where it is installed")
    df = traj.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == len(traj)


def test_to_pandas_without_pandas_says_what_to_install(walk, monkeypatch):
    traj = process(ins_py.Engine(), *walk)
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="pip install pandas"):
        traj.to_pandas()


def test_empty_input():
    traj = ins_py.Engine().process(time=np.zeros(0), gyroscope=np.zeros((0, 3)), accelerometer=np.zeros((0, 3)))
    assert len(traj) == 0 and traj.position.shape == (0, 3)


# --- the GIL is released while process works -------------------------------------------------


def big(n, seed):
    t, g, a, _ = still_then_walk(n, seed=seed)
    return t, g, a


def test_two_threads_running_process_overlap_in_time():
    """Each call's [start, end] interval, measured around the call; the second
    thread starts 0.1 s after the first. The switch interval is made huge so
    that the GIL changes hands only when a thread lets go of it: if process held
    it, the second call could only start after the first had returned and its
    thread had finished (no overlap at all)."""
    inputs = [big(400_000, s) for s in (1, 2)]
    spans = [(0.0, 0.0), (0.0, 0.0)]
    barrier = threading.Barrier(2)

    def work(k):
        e = ins_py.Engine()
        barrier.wait()
        if k == 1:
            time.sleep(0.1)
        t0 = time.perf_counter()
        process(e, *inputs[k])
        spans[k] = (t0, time.perf_counter())

    interval = sys.getswitchinterval()
    sys.setswitchinterval(100.0)
    try:
        threads = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
    finally:
        sys.setswitchinterval(interval)
    (s0, e0), (s1, e1) = spans
    overlap = min(e0, e1) - max(s0, s1)
    shorter = min(e0 - s0, e1 - s1)
    print(f"spans {e0 - s0:.3f} s and {e1 - s1:.3f} s, overlap {overlap:.3f} s ({overlap / shorter:.0%} of the shorter)")
    assert overlap > 0.25 * shorter


def test_python_runs_while_process_works():
    """The main thread keeps running Python code for most of a process call in
    another thread (with the GIL held it would only start once the call returned)."""
    t, g, a = big(400_000, 3)
    t0 = time.perf_counter()
    process(ins_py.Engine(), t, g, a)
    alone = time.perf_counter() - t0
    done = threading.Event()
    ticks = 0

    def work():
        process(ins_py.Engine(), t, g, a)
        done.set()

    th = threading.Thread(target=work)
    th.start()
    t0 = time.perf_counter()
    while not done.is_set():
        ticks += 1
    running = time.perf_counter() - t0
    th.join()
    print(f"process alone {alone:.3f} s; the main thread ran Python for {running:.3f} s beside it ({ticks} iterations)")
    assert running > 0.5 * alone


def test_one_engine_shared_by_threads_takes_turns(walk):
    t, g, a, m = walk
    ref = process(ins_py.Engine(), t, g, a, m)
    e = ins_py.Engine()
    results = []
    chunks = [slice(0, 1000), slice(1000, 2000)]
    lock = threading.Lock()

    def work(s, last):
        with lock:  # order the chunks; the engine itself only serialises
            results.append(process(e, t[s], g[s], a[s], m[s], finish=last))

    for s, last in zip(chunks, (False, True)):
        th = threading.Thread(target=work, args=(s, last))
        th.start()
        th.join()
    np.testing.assert_array_equal(np.concatenate([r.position for r in results]), ref.position)


# --- throughput -------------------------------------------------------------------------------


def test_one_million_samples_through_process(excerpt):
    """A million samples go through `process` in one call and come back whole.
    Speed is measured by the benchmark `bench/bench_process.py`, not here:
    timed unit tests are not how this project checks speed."""
    n = 1_000_000
    reps = -(-n // len(excerpt))
    dt = np.median(np.diff(excerpt.time))
    t = np.arange(n) * dt
    g = np.tile(excerpt.gyroscope, (reps, 1))[:n]
    a = np.tile(excerpt.accelerometer, (reps, 1))[:n]
    traj = ins_py.Engine(ins_py.Config(mode="zupt")).process(time=t, gyroscope=g, accelerometer=a)
    assert len(traj) == n
    assert traj.position.shape == (n, 3)
    assert np.isfinite(traj.position).all()


# --- Engine(config, model=...) ----------------------------------------------

ANN = {"boundary": -0.7}  # the tiny sim_model is less sure than the thesis' network (-0.99)


@pytest.mark.parametrize("mode", ["ann", "ann-sillystatus"])
def test_ann_modes_run_with_a_model(sim_model, mode):
    sim = ins_py.simulate("discontinuous", seed=2)
    traj = ins_py.Engine(ins_py.Config(mode=mode, ann=ANN), model=sim_model).process(**sim.inputs())
    assert len(traj) == len(sim)
    assert np.isfinite(traj.nn_raw).all() and np.isfinite(traj.nn_filtered).all()
    assert (traj.still == sim.truth_still).mean() > 0.9, "the network finds the stops"
    if mode == "ann-sillystatus":
        err = np.hypot(*(traj.position[-1, :2] - sim.truth_position[-1, :2]))
        assert err < 1.0, f"final error {err:.2f} m"


def test_eskf_with_the_ann_detector_and_models_in_other_modes(sim_model, walk):
    cfg = ins_py.Config(mode="eskf", eskf={"detector": "ann"}, ann=ANN)
    with pytest.raises(ins_py.ModelError, match="needs a network model"):
        ins_py.Engine(cfg)
    traj = process(ins_py.Engine(cfg, model=sim_model), *walk)
    assert np.isfinite(traj.nn_raw).all()
    # any mode takes a model: the network's outputs come along
    zupt = process(ins_py.Engine(ins_py.Config(mode="zupt"), model=sim_model), *walk)
    assert np.isfinite(zupt.nn_filtered).all()
    np.testing.assert_array_equal(zupt.position, process(ins_py.Engine(ins_py.Config(mode="zupt")), *walk).position)


def test_model_as_a_path_or_from_the_configuration(sim_model, walk, tmp_path):
    path = tmp_path / "m.npz"
    sim_model.save(path)
    a = process(ins_py.Engine(ins_py.Config(mode="ann"), model=sim_model), *walk)
    b = process(ins_py.Engine(ins_py.Config(mode="ann"), model=str(path)), *walk)
    c = process(ins_py.Engine(ins_py.Config(mode="ann", ann={"model": str(path)})), *walk)
    np.testing.assert_array_equal(a.nn_raw, b.nn_raw)
    np.testing.assert_array_equal(a.position, c.position)
    with pytest.raises(ins_py.MissingFileError, match="absent.npz"):
        ins_py.Engine(ins_py.Config(mode="ann", ann={"model": str(tmp_path / "absent.npz")}))
    with pytest.raises(ins_py.InputError, match="model: expected a TdnnModel"):
        ins_py.Engine(ins_py.Config(mode="ann"), model=3)


def test_streaming_with_a_model_equals_process(sim_model, walk):
    t, g, a, m = walk
    cfg = ins_py.Config(mode="ann-sillystatus", ann=ANN)
    batch = process(ins_py.Engine(cfg, model=sim_model), t, g, a, m)
    e = ins_py.Engine(cfg, model=sim_model)
    outs = [o for k in range(len(t)) if (o := e.step(t[k], g[k], a[k], m[k])) is not None] + e.finish()
    np.testing.assert_array_equal(np.array([o.nn_raw for o in outs]), batch.nn_raw)
    np.testing.assert_array_equal(np.array([o.position for o in outs]), batch.position)


def test_smoothed_stream_follows_the_causal_one(excerpt):
    """``Engine.smoothed()`` with ``eskf.smoother.enabled``: one smoothed output
    per causal output, same order, the causal stream unchanged, strides corrected."""
    rows = zip(excerpt.time, excerpt.gyroscope, excerpt.accelerometer)
    plain, engine = ins_py.Engine(), ins_py.Engine(ins_py.Config(eskf={"smoother": {"enabled": True}}))
    causal, reference, smoothed = [], [], []
    for t, g, a in rows:
        o = engine.step(t, g, a)
        if o is not None:
            causal.append(o)
        r = plain.step(t, g, a)
        if r is not None:
            reference.append(r)
        smoothed += engine.smoothed()
    causal += engine.finish()
    reference += plain.finish()
    smoothed += engine.smoothed()
    assert [o.position for o in causal] == [o.position for o in reference]
    assert [o.index for o in smoothed] == [o.index for o in causal]
    assert smoothed[-1].position == causal[-1].position
    moved = max(np.linalg.norm(np.subtract(s.position, o.position)) for s, o in zip(smoothed, causal))
    assert moved > 0.01, moved  # 0.29 m at most over the excerpt's strides
    assert plain.smoothed() == []


def test_absurd_samples_and_clock_restarts_are_counted():
    """docs/reliability.md, "Input faults": a finite but absurd value is refused
    and counted, a clock that restarts is re-anchored and counted."""
    n = 600
    t = np.arange(n) * 0.01
    t[400:] -= 3.5  # the device restarts: its clock jumps back
    g = np.zeros((n, 3))
    a = np.tile([0.0, 0.0, 1.0], (n, 1))
    a[300, 0] = 1e308
    traj = ins_py.Engine().process(time=t, gyroscope=g, accelerometer=a)
    assert len(traj) == n - 1
    assert traj.stats["rejected_out_of_range"] == 1
    assert traj.stats["clock_restarts"] == 1
    assert np.isfinite(traj.position).all()
    assert (np.diff(traj.time) > 0).all(), "the engine's time goes on through the restart"
