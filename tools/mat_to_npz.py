#!/usr/bin/env python3
"""Convert the .mat written by tools/export_tdnn.m into an ins TDNN model (.npz).

    python tools/mat_to_npz.py tdnn.mat model.npz

MATLAB cannot write .npz; export_tdnn.m saves the model-format arrays as MATLAB
variables of the same names (docs/model-format.md). This script only fixes
shapes and types: MATLAB matrices are 2-D (a scalar is 1x1, a vector 1xn or nx1),
strings are char rows, and the channel list is one comma-separated string.
Needs numpy and scipy (scipy.io.loadmat reads -v7 files, not -v7.3).
"""
import argparse

import numpy as np

STRINGS = {"format", "name", "transfer1", "transfer2"}
STRING_LISTS = {"channels"}
FLOAT_SCALARS = {"sample_rate_hz", "in_ymin", "in_ymax", "out_ymin", "out_ymax", "fb_ymin", "fb_ymax"}
INT_SCALARS = {"score_output"}
INT_VECTORS = {"input_delays", "in_keep", "out_keep", "feedback_delays"}
FLOAT_VECTORS = {"in_xmin", "in_xmax", "out_xmin", "out_xmax", "fb_xmin", "fb_xmax", "b1", "b2", "out_const"}
MATRICES = {"IW", "LW", "FW"}
KNOWN = STRINGS | STRING_LISTS | FLOAT_SCALARS | INT_SCALARS | INT_VECTORS | FLOAT_VECTORS | MATRICES


def _string(v):
    a = np.asarray(v)
    if a.size == 0:
        return ""
    return "".join(str(s) for s in a.reshape(-1)).strip()


def _integers(name, v):
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if not np.all(a == np.round(a)):
        raise ValueError(f"{name}: expected integers, found {a}")
    return a.astype(np.int64)


def convert(mat):
    """dict of MATLAB variables (scipy.io.loadmat) -> dict of model arrays."""
    out = {}
    for k, v in mat.items():
        if k.startswith("__"):
            continue
        if k not in KNOWN:
            raise ValueError(f"{k}: not a model-format variable (known: {', '.join(sorted(KNOWN))})")
        if k in STRINGS:
            out[k] = np.array(_string(v))
        elif k in STRING_LISTS:
            out[k] = np.array([s.strip() for s in _string(v).split(",") if s.strip()])
        elif k in FLOAT_SCALARS:
            a = np.asarray(v, dtype=np.float64).reshape(-1)
            if a.size != 1:
                raise ValueError(f"{k}: expected a scalar, found {a.size} values")
            out[k] = np.array(a[0])
        elif k in INT_SCALARS:
            a = _integers(k, v)
            if a.size != 1:
                raise ValueError(f"{k}: expected a scalar, found {a.size} values")
            out[k] = np.array(a[0])
        elif k in INT_VECTORS:
            out[k] = _integers(k, v)
        elif k in FLOAT_VECTORS:
            out[k] = np.asarray(v, dtype=np.float64).reshape(-1)
        else:
            a = np.asarray(v, dtype=np.float64)
            if a.ndim != 2:
                raise ValueError(f"{k}: expected a matrix, found shape {a.shape}")
            out[k] = np.ascontiguousarray(a)
    return out


def main(argv=None):
    import scipy.io

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mat")
    ap.add_argument("npz")
    a = ap.parse_args(argv)
    arrays = convert(scipy.io.loadmat(a.mat))
    np.savez(a.npz, **arrays)


if __name__ == "__main__":
    main()
