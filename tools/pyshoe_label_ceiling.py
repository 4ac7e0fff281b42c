#!/usr/bin/env python3
"""How well can any detector agree with pyshoe's `Still vicon` label, sample by sample?

The label is derived from the motion capture at 200 Hz and flickers at the
boundaries of every stance (runs of 1-5 samples are common). This scores the
label *against itself* after the smallest changes a real detector must make,
with the same per-sample F1 (of "still") and false-still share of truly moving
samples as `ins-cli eval`, averaged over trials:

- delayed by k samples: a perfect detector that decides k samples late
  (a causal network, the LKF and the model's tick all add delay);
- median-filtered over w samples: a perfect detector that cannot flicker
  faster than w samples;
- eroded by k samples: still only where the label is still for k samples on
  both sides (a perfect, non-causal detector that never calls a moving sample
  still: no false still, at the cost of recall).

Usage: python tools/pyshoe_label_ceiling.py [DIR] [--trials NAME,NAME,...]
(DIR defaults to ../shared/data/pyshoe_vicon; numpy only).
"""

import argparse
import pathlib

import numpy as np


def f1_false_still(est, truth):
    tp = np.sum(est & truth)
    fp = np.sum(est & ~truth)
    fn = np.sum(~est & truth)
    p = tp / max(tp + fp, 1)
    r = tp / max(tp + fn, 1)
    f1 = 2 * p * r / max(p + r, 1e-12)
    return f1, fp / max(np.sum(~truth), 1)


def delayed(s, k):
    return np.concatenate([np.repeat(s[:1], k), s[: len(s) - k]]) if k else s


def median(s, w):
    h = w // 2
    pad = np.concatenate([np.repeat(s[:1], h), s, np.repeat(s[-1:], h)]).astype(np.int8)
    win = np.lib.stride_tricks.sliding_window_view(pad, w)
    return win.sum(axis=1) * 2 > w


def eroded(s, k):
    pad = np.concatenate([np.zeros(k, bool), s, np.zeros(k, bool)])
    return np.lib.stride_tricks.sliding_window_view(pad, 2 * k + 1).all(axis=1)


def main():
    here = pathlib.Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?", default=here / "../../shared/data/pyshoe_vicon", type=pathlib.Path)
    ap.add_argument("--trials", default="", help="comma-separated trial names (default: all)")
    a = ap.parse_args()
    files = sorted(a.dir.glob("*_truth.csv"))
    if a.trials:
        want = set(a.trials.split(","))
        files = [f for f in files if f.name[: -len("_truth.csv")] in want]
    if not files:
        raise SystemExit(f"no *_truth.csv in {a.dir}")
    labels = []
    for f in files:
        header = f.open().readline().strip().split(",")
        col = header.index("Still vicon")
        labels.append(np.loadtxt(f, delimiter=",", skiprows=1, usecols=col) > 0.5)
    print(f"{len(labels)} trials; label runs of at most 5 samples: "
          f"{np.mean([np.mean(np.diff(np.flatnonzero(np.diff(s.astype(int)))) <= 5) for s in labels]):.2f}")
    print("transform                      mean F1   mean false still")
    rows = [(f"delayed {k} samples ({k * 5} ms)", lambda s, k=k: delayed(s, k)) for k in (1, 2, 4, 10, 20)]
    rows += [(f"median over {w} samples", lambda s, w=w: median(s, w)) for w in (5, 11, 21)]
    rows += [(f"eroded by {k} samples", lambda s, k=k: eroded(s, k)) for k in (1, 2, 4, 10)]
    for name, fn in rows:
        r = np.array([f1_false_still(fn(s), s) for s in labels])
        print(f"{name:<30} {r[:, 0].mean():7.3f}   {100 * r[:, 1].mean():6.2f} %")


if __name__ == "__main__":
    main()
