#!/usr/bin/env python3
"""Peer latencies for the TDNN bench: numpy and onnxruntime on the same network.

    cargo bench -p ins-benches --bench tdnn     # writes <target>/tdnn_bench_model.npz
    python benches/peer_tdnn.py [--target-dir DIR]

Runs the bench's model (41 taps x 6 channels, 15 tansig hidden, 1 purelin output)
single-sample (a streaming delay line, one sample per call) and batched
(100 000 samples), in numpy (float64) and onnxruntime (float32, one thread, as
criterion measures one core), checks that they agree with the float64 reference,
and prints per-sample latencies with the ratios against criterion's medians
(<target>/criterion/tdnn_step/new/estimates.json, tdnn_batch/100000/...).
Needs numpy, onnx, onnxruntime.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tools"))
import tdnn_reference  # noqa: E402

BATCH = 100_000


def inputs(n, seed=42):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 86.0
    walk = np.sin(2 * t)
    x = np.stack(
        [60 * walk, 30 * np.cos(3.1 * t), 10 * walk, 0.3 * walk, 0.2 * np.sin(4 * t), 1 + 0.25 * walk], axis=1
    )
    return x + rng.normal(0, [1, 1, 1, 0.01, 0.01, 0.01], size=x.shape)


def windows(m, x):
    """N x (D*Cp) tapped-delay-line matrix (MATLAB column order), processed inputs."""
    u = x[:, m["in_keep"]]
    if m["in_map"] is not None:
        u = tdnn_reference.mapminmax_apply(u, m["in_map"])
    maxd = max(m["input_delays"])
    upad = np.vstack([np.repeat(u[:1], maxd, axis=0), u])
    n = x.shape[0]
    return np.hstack([upad[maxd - d : maxd - d + n] for d in m["input_delays"]])


def post(m, n2):
    return tdnn_reference.mapminmax_reverse(n2, m["out_map"]) if m["out_map"] is not None else n2


def numpy_single(m, x, reps):
    """Streaming numpy: shift the window, one matrix-vector product per sample."""
    iw, b1, lw, b2 = m["IW"], m["b1"], m["LW"], m["b2"]
    keep, delays = m["in_keep"], m["input_delays"]
    cp, maxd = len(keep), max(m["input_delays"])
    assert delays == list(range(maxd + 1)), "bench model has contiguous delays"
    xmin, xmax, ymin, ymax = m["in_map"]
    gain = (ymax - ymin) / (xmax - xmin)
    # window in MATLAB order: block j = delay j, so the newest sample comes first
    win = np.repeat(((x[0, keep] - xmin) * gain + ymin)[None, :], maxd + 1, axis=0).reshape(-1)
    out = np.empty(reps)
    t0 = time.perf_counter()
    for i in range(reps):
        u = (x[i, keep] - xmin) * gain + ymin
        win[cp:] = win[:-cp].copy()
        win[:cp] = u
        a = np.tanh(iw @ win + b1)
        out[i] = post(m, lw @ a + b2)[0]
    dt = (time.perf_counter() - t0) / reps
    return dt, out


def onnx_model(m):
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    iw = m["IW"].T.astype(np.float32)
    lw = m["LW"].T.astype(np.float32)
    nodes = [
        helper.make_node("MatMul", ["p", "IWt"], ["z1"]),
        helper.make_node("Add", ["z1", "b1"], ["n1"]),
        helper.make_node("Tanh", ["n1"], ["a1"]),
        helper.make_node("MatMul", ["a1", "LWt"], ["z2"]),
        helper.make_node("Add", ["z2", "b2"], ["y"]),
    ]
    inits = [
        numpy_helper.from_array(iw, "IWt"),
        numpy_helper.from_array(m["b1"].astype(np.float32), "b1"),
        numpy_helper.from_array(lw, "LWt"),
        numpy_helper.from_array(m["b2"].astype(np.float32), "b2"),
    ]
    g = helper.make_graph(
        nodes,
        "tdnn",
        [helper.make_tensor_value_info("p", TensorProto.FLOAT, ["N", iw.shape[0]])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", lw.shape[1]])],
        inits,
    )
    model = helper.make_model(g, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    return model.SerializeToString()


def criterion_ns(target, *path):
    p = os.path.join(target, "criterion", *path, "new", "estimates.json")
    try:
        with open(p) as f:
            return json.load(f)["median"]["point_estimate"]
    except OSError:
        return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    default_target = os.environ.get("CARGO_TARGET_DIR", os.path.join(HERE, "..", "target"))
    ap.add_argument("--target-dir", default=default_target)
    ap.add_argument("--single", type=int, default=20_000, help="samples for the single-sample loops")
    a = ap.parse_args()
    model_path = os.path.join(a.target_dir, "tdnn_bench_model.npz")
    m = tdnn_reference.load(model_path)
    x = inputs(BATCH)
    ref = tdnn_reference.forward(m, x)[:, 0]

    # numpy single sample
    np_single, y = numpy_single(m, x, a.single)
    assert np.allclose(y, ref[: a.single], atol=1e-9), "numpy streaming disagrees with the reference"

    # numpy batch (the float64 reference itself)
    t0 = time.perf_counter()
    yb = tdnn_reference.forward(m, x)[:, 0]
    np_batch = (time.perf_counter() - t0) / BATCH
    assert np.allclose(yb, ref)

    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    sess = ort.InferenceSession(onnx_model(m), so, providers=["CPUExecutionProvider"])
    p = windows(m, x).astype(np.float32)
    # onnxruntime single sample: one run per sample on a 1 x 246 window
    for i in range(200):
        sess.run(["y"], {"p": p[i : i + 1]})
    n1 = a.single
    ys = np.empty(n1)
    t0 = time.perf_counter()
    for i in range(n1):
        ys[i] = sess.run(["y"], {"p": p[i : i + 1]})[0][0, 0]
    ort_single = (time.perf_counter() - t0) / n1
    assert np.allclose(post(m, ys), ref[:n1], atol=1e-4), "onnxruntime disagrees with the reference"
    # onnxruntime batch
    sess.run(["y"], {"p": p[:1000]})
    t0 = time.perf_counter()
    yo = sess.run(["y"], {"p": p})[0][:, 0]
    ort_batch = (time.perf_counter() - t0) / BATCH
    assert np.allclose(post(m, yo), ref, atol=1e-4)

    step = criterion_ns(a.target_dir, "tdnn_step")
    batch = criterion_ns(a.target_dir, "tdnn_batch", str(BATCH))
    batch = batch / BATCH if batch is not None else None
    print(f"model: {model_path}  (IW {m['IW'].shape}, {m['IW'].size} multiply-adds per sample)")
    print(f"{'':28}{'per sample':>14}{'vs ins':>12}")

    def row(name, sec, ours):
        ratio = f"{sec * 1e9 / ours:10.1f}x" if ours else "         -"
        print(f"{name:28}{sec * 1e9:11.0f} ns{ratio:>12}")

    print(f"{'ins tdnn_step (criterion)':28}{step:11.1f} ns" if step else "ins tdnn_step: no criterion data")
    row("numpy single sample", np_single, step)
    row("onnxruntime single sample", ort_single, step)
    print(f"{'ins tdnn_batch (criterion)':28}{batch:11.1f} ns" if batch else "ins tdnn_batch: no criterion data")
    row("numpy batch", np_batch, batch)
    row("onnxruntime batch (1 thr)", ort_batch, batch)
    if step:
        ok = ort_single * 1e9 / step >= 80
        print(f"tdnn_step vs onnxruntime single: {ort_single * 1e9 / step:.0f}x ({'meets' if ok else 'MISSES'} >= 80x)")


if __name__ == "__main__":
    main()
