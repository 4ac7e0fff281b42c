#!/usr/bin/env python3
"""Generate the committed TDNN test fixtures (crates/ins-core/tests/fixtures/tdnn/).

    python tools/make_tdnn_fixtures.py

Each fixture is a model NAME.npz plus NAME_io.npz with `inputs` (N x C) and
`expected` (N x K), the float64 outputs of tools/tdnn_reference.py. The Rust
tests read them without Python. Deterministic (fixed seeds).

- matlab: the thesis' network exactly as MATLAB's timedelaynet holds it (delays
  0:40, 15 tansig hidden, 1 purelin output, removeconstantrows removing a constant
  channel, mapminmax on inputs and outputs with settings computed from training
  data as MATLAB does), written as the .mat that tools/export_tdnn.m produces
  (MATLAB shapes: column vectors, 1x1 scalars, char rows) and converted with
  tools/mat_to_npz.py.
- small: sparse delays, logsig/tansig, 3 outputs of which removeconstantrows
  removed one, IW stored in Fortran order.
- narx: output feedback (thesis 5.4) with a feedback mapminmax, savez_compressed.
- softmax: a 2-class classifier on derived channels, LW stored as float32.
"""
import os
import sys
import tempfile

import numpy as np
import scipy.io

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mat_to_npz  # noqa: E402
import tdnn_reference  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "crates", "ins-core", "tests", "fixtures", "tdnn")


def imu_like(rng, n, c):
    """Smooth random signals with still and moving stretches."""
    t = np.arange(n)
    x = np.zeros((n, c))
    for j in range(c):
        f = rng.uniform(0.01, 0.2)
        x[:, j] = rng.normal(0, 1) + rng.uniform(0.2, 2.0) * np.sin(2 * np.pi * f * t + rng.uniform(0, 6))
    x += rng.normal(0, 0.05, size=x.shape)
    return x


def write_io(name, model_path, inputs):
    m = tdnn_reference.load(model_path)
    expected = tdnn_reference.forward(m, inputs)
    np.savez(os.path.join(OUT, f"{name}_io.npz"), inputs=inputs, expected=expected)
    print(f"{name}: {inputs.shape} -> {expected.shape}, |y| max {np.abs(expected).max():.3f}")


def matlab_fixture(rng):
    channels = ["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"]
    # training data as the thesis records it: deg/s and g; gyr_z constant (a
    # planar rig), so removeconstantrows drops it
    train = imu_like(rng, 4000, 6) * np.array([40, 40, 40, 0.3, 0.3, 0.3]) + np.array([0, 0, 0, 0, 0, 1.0])
    train[:, 2] = 0.25
    targets = (np.sin(np.arange(4000) / 60.0) > 0).astype(float)  # 0 still, 1 moving
    xmin_all, xmax_all = train.min(axis=0), train.max(axis=0)
    keep = np.nonzero(xmax_all > xmin_all)[0]  # MATLAB: keep = find(max ~= min)
    H, D = 15, 41
    IW = rng.normal(0, 0.25, size=(H, D * len(keep)))
    b1 = rng.normal(0, 0.5, size=(H, 1))
    LW = rng.normal(0, 0.6, size=(1, H))
    b2 = rng.normal(0, 0.2, size=(1, 1))
    # what export_tdnn.m saves (MATLAB shapes: row/column vectors, 1x1 scalars)
    mat = {
        "format": "ins-tdnn/1",
        "name": "TDNN_fixture_matlab",
        "channels": ",".join(channels),
        "sample_rate_hz": np.array([[86.0]]),
        "input_delays": np.arange(D, dtype=float).reshape(1, -1),
        "in_keep": keep.astype(float).reshape(1, -1),  # keep - 1
        "in_xmin": xmin_all[keep].reshape(-1, 1),
        "in_xmax": xmax_all[keep].reshape(-1, 1),
        "in_ymin": np.array([[-1.0]]),
        "in_ymax": np.array([[1.0]]),
        "IW": IW,
        "b1": b1,
        "transfer1": "tansig",
        "LW": LW,
        "b2": b2,
        "transfer2": "purelin",
        "out_xmin": np.array([[targets.min()]]),
        "out_xmax": np.array([[targets.max()]]),
        "out_ymin": np.array([[-1.0]]),
        "out_ymax": np.array([[1.0]]),
    }
    with tempfile.TemporaryDirectory() as d:
        mp = os.path.join(d, "tdnn.mat")
        scipy.io.savemat(mp, mat)
        arrays = mat_to_npz.convert(scipy.io.loadmat(mp))
    path = os.path.join(OUT, "matlab.npz")
    np.savez(path, **arrays)
    test = imu_like(rng, 240, 6) * np.array([40, 40, 40, 0.3, 0.3, 0.3]) + np.array([0, 0, 0, 0, 0, 1.0])
    write_io("matlab", path, test)  # gyr_z varies here: the net must ignore it


def small_fixture(rng):
    channels = np.array(["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"])
    delays = np.array([0, 1, 2, 4, 7])
    H, C = 5, 6
    IW = rng.normal(0, 0.4, size=(H, len(delays) * C))
    path = os.path.join(OUT, "small.npz")
    np.savez(
        path,
        format=np.array("ins-tdnn/1"),
        name=np.array("small"),
        channels=channels,
        sample_rate_hz=np.array(200.0),
        input_delays=delays,
        in_xmin=np.full(C, -2.0),
        in_xmax=np.full(C, 3.0),
        in_ymin=np.array(-0.5),
        in_ymax=np.array(0.5),
        IW=np.asfortranarray(IW),
        b1=rng.normal(0, 0.3, size=H),
        transfer1=np.array("logsig"),
        LW=rng.normal(0, 0.8, size=(2, H)),
        b2=rng.normal(0, 0.2, size=2),
        transfer2=np.array("tansig"),
        out_xmin=np.array([0.0, -4.0]),
        out_xmax=np.array([2.0, 4.0]),
        out_keep=np.array([0, 2]),
        out_const=np.array([0.0, 0.5, 0.0]),
        score_output=np.array(2),
    )
    write_io("small", path, imu_like(rng, 60, C))


def narx_fixture(rng):
    H, C, K = 4, 6, 1
    delays = np.arange(4)
    fb = np.array([1, 2])
    path = os.path.join(OUT, "narx.npz")
    np.savez_compressed(
        path,
        channels=np.array(["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"]),
        sample_rate_hz=np.array(86.0),
        input_delays=delays,
        IW=rng.normal(0, 0.3, size=(H, len(delays) * C)),
        b1=rng.normal(0, 0.3, size=H),
        LW=rng.normal(0, 0.8, size=(K, H)),
        b2=rng.normal(0, 0.2, size=K),
        feedback_delays=fb,
        FW=rng.normal(0, 0.5, size=(H, len(fb) * K)),
        fb_xmin=np.array([-1.5]),
        fb_xmax=np.array([1.5]),
    )
    write_io("narx", path, imu_like(rng, 50, C))


def softmax_fixture(rng):
    channels = np.array(["gyr_norm", "acc_norm", "acc_dev", "gyr_absmax"])
    delays = np.arange(6)
    H, C = 6, 4
    path = os.path.join(OUT, "softmax.npz")
    np.savez(
        path,
        channels=channels,
        sample_rate_hz=np.array(100.0),
        input_delays=delays,
        IW=rng.normal(0, 0.3, size=(H, len(delays) * C)),
        b1=rng.normal(0, 0.3, size=H),
        transfer1=np.array("tansig"),
        LW=rng.normal(0, 1.0, size=(2, H)).astype(np.float32),
        b2=rng.normal(0, 0.2, size=2),
        transfer2=np.array("softmax"),
    )
    write_io("softmax", path, np.abs(imu_like(rng, 40, C)))


def main():
    os.makedirs(OUT, exist_ok=True)
    rng = np.random.default_rng(20170601)
    matlab_fixture(rng)
    small_fixture(rng)
    narx_fixture(rng)
    softmax_fixture(rng)


if __name__ == "__main__":
    main()
