#!/usr/bin/env python3
"""Float64 numpy reference of the ins TDNN forward pass (docs/model-format.md).

Written straight from MATLAB's definitions, independent of the Rust code, so the
Rust tests can compare against outputs computed here. numpy only.

    python tools/tdnn_reference.py MODEL.npz INPUTS.npy [-o OUTPUTS.npy]

INPUTS is N x C (raw channel values, model channel order, model rate); OUTPUTS is
N x K. Warm-up as in the engine: history before the first sample is the first
sample repeated; fed-back outputs (NARX) start at zero in the processed domain.
"""
import argparse
import sys

import numpy as np

DEFAULT_CHANNELS = ["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"]
FORMAT = "ins-tdnn/1"


def _softmax(n):
    e = np.exp(n - n.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)


TRANSFER = {
    "tansig": lambda n: 2.0 / (1.0 + np.exp(-2.0 * n)) - 1.0,
    "logsig": lambda n: 1.0 / (1.0 + np.exp(-n)),
    "purelin": lambda n: n,
    "hardlims": lambda n: np.where(n >= 0.0, 1.0, -1.0),
    "softmax": _softmax,
}


def _scalar(a):
    a = np.asarray(a)
    return a.reshape(-1)[0].item()


def load(path):
    """Read a model file into a dict with every default filled in."""
    with np.load(path, allow_pickle=False) as z:
        f = {k: z[k] for k in z.files}
    if "format" in f and str(_scalar(f["format"])) != FORMAT:
        raise ValueError(f"format: {f['format']} is not {FORMAT}")
    m = {}
    m["channels"] = [str(c) for c in f.get("channels", np.array(DEFAULT_CHANNELS))]
    m["sample_rate_hz"] = float(_scalar(f["sample_rate_hz"]))
    m["input_delays"] = [int(d) for d in f.get("input_delays", np.arange(41))]
    m["in_keep"] = [int(i) for i in f.get("in_keep", np.arange(len(m["channels"])))]
    for p in ("in", "out", "fb"):
        if f"{p}_xmin" in f:
            m[f"{p}_map"] = (
                np.asarray(f[f"{p}_xmin"], dtype=np.float64),
                np.asarray(f[f"{p}_xmax"], dtype=np.float64),
                float(_scalar(f.get(f"{p}_ymin", -1.0))),
                float(_scalar(f.get(f"{p}_ymax", 1.0))),
            )
        else:
            m[f"{p}_map"] = None
    for k in ("IW", "b1", "LW", "b2"):
        m[k] = np.asarray(f[k], dtype=np.float64)
    m["transfer1"] = str(_scalar(f.get("transfer1", "tansig")))
    m["transfer2"] = str(_scalar(f.get("transfer2", "purelin")))
    if "out_keep" in f:
        m["out_keep"] = [int(i) for i in f["out_keep"]]
        m["out_const"] = np.asarray(f["out_const"], dtype=np.float64)
    else:
        m["out_keep"] = None
    if "feedback_delays" in f:
        m["feedback_delays"] = [int(d) for d in f["feedback_delays"]]
        m["FW"] = np.asarray(f["FW"], dtype=np.float64)
    else:
        m["feedback_delays"] = None
    return m


def _gain(xmin, xmax, ymin, ymax):
    with np.errstate(divide="ignore", invalid="ignore"):
        g = (ymax - ymin) / (xmax - xmin)
    return np.where(np.isfinite(g), g, 1.0)


def mapminmax_apply(x, settings):
    xmin, xmax, ymin, ymax = settings
    return (x - xmin) * _gain(xmin, xmax, ymin, ymax) + ymin


def mapminmax_reverse(y, settings):
    xmin, xmax, ymin, ymax = settings
    return (y - ymin) / _gain(xmin, xmax, ymin, ymax) + xmin


def forward(m, x):
    """N x C raw inputs -> N x K outputs, float64."""
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[0]
    u = x[:, m["in_keep"]]
    if m["in_map"] is not None:
        u = mapminmax_apply(u, m["in_map"])
    maxd = max(m["input_delays"])
    upad = np.vstack([np.repeat(u[:1], maxd, axis=0), u])
    # MATLAB's tapped delay line: [u(t-d1); u(t-d2); ...], one block per delay
    p = np.hstack([upad[maxd - d : maxd - d + n] for d in m["input_delays"]])
    z = p @ m["IW"].T + m["b1"]
    f1 = TRANSFER[m["transfer1"]]
    f2 = TRANSFER[m["transfer2"]]

    def post(n2):
        y = n2
        if m["out_map"] is not None:
            y = mapminmax_reverse(y, m["out_map"])
        if m["out_keep"] is not None:
            full = np.broadcast_to(m["out_const"], y.shape[:-1] + m["out_const"].shape).copy()
            full[..., m["out_keep"]] = y
            y = full
        return y

    if m["feedback_delays"] is None:
        return post(f2(f1(z) @ m["LW"].T + m["b2"]))
    k = len(m["out_const"]) if m["out_keep"] is not None else m["b2"].shape[0]
    hist = []
    out = np.zeros((n, k))
    for t in range(n):
        zt = z[t].copy()
        for j, d in enumerate(m["feedback_delays"]):
            if t >= d:
                zt += m["FW"][:, j * k : (j + 1) * k] @ hist[t - d]
        y = post(f2(f1(zt) @ m["LW"].T + m["b2"]))
        out[t] = y
        hist.append(mapminmax_apply(y, m["fb_map"]) if m["fb_map"] is not None else y)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model")
    ap.add_argument("inputs", help=".npy, N x C")
    ap.add_argument("-o", "--out", help="write N x K outputs here (.npy); default: print")
    a = ap.parse_args(argv)
    y = forward(load(a.model), np.load(a.inputs))
    if a.out:
        np.save(a.out, y)
    else:
        np.savetxt(sys.stdout, y, fmt="%.10g")


if __name__ == "__main__":
    main()
