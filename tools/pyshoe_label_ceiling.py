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
  still: no false still, at the cost of recall);
- behind the look-ahead of L samples (thesis 6.3 step 2 as `ins` runs it: a
  sample is still only if the detector says still for it and the L samples
  after it): what a *perfect* detector reaches at `detector.lookahead = L`;
- behind the opening look-ahead of L samples (`detector.lookahead_rule =
  "open"`: still only inside a run of at least L + 1 still decisions, short
  runs dropped, long stances kept whole): what a *perfect* detector reaches
  with that rule;
- the published pyshoe detectors (`Still shoe` … columns of the truth files,
  thresholds tuned per trial by pyshoe);
- an oracle threshold on |ω| (5-sample centred mean), chosen per trial with
  the truth as the best F1 with at most 2 % false still (or the least false
  still where none keeps to 2 %): how well the label can be told from the gyro
  at all when the threshold may differ per trial.

The delayed and median rows are not bounds for a detector with a look-ahead
(a detector may decide late about a sample); the look-ahead rows are, for the
operating point and rule they name.

Usage: python tools/pyshoe_label_ceiling.py [DIR] [--trials NAME,NAME,...] [--per-trial]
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


def behind_lookahead(s, n):
    if n == 0:
        return s
    pad = np.concatenate([s, np.ones(n, bool)])
    return np.lib.stride_tricks.sliding_window_view(pad, n + 1).all(axis=1)


def opened(s, n):
    """Still where some window of n + 1 samples containing the sample is all still."""
    if n == 0:
        return s
    er = behind_lookahead(s, n)
    out = er.copy()
    for k in range(1, n + 1):
        out[k:] |= er[:-k]
    return out


def oracle_gyro_threshold(gyr_norm, s, limit=0.02):
    """Best F1 over per-trial |ω| thresholds (deg/s) with at most `limit` false still
    (where no threshold keeps to the limit: the one with the least false still)."""
    g = np.convolve(gyr_norm, np.ones(5) / 5, "same")
    r = [f1_false_still(g < th, s) for th in (2, 3, 5, 7, 10, 15, 20, 30, 40, 60, 80, 120)]
    ok = [x for x in r if x[1] <= limit]
    return max(ok) if ok else min(r, key=lambda x: x[1])


def main():
    here = pathlib.Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?", default=here / "../../shared/data/pyshoe_vicon", type=pathlib.Path)
    ap.add_argument("--trials", default="", help="comma-separated trial names (default: all)")
    ap.add_argument("--per-trial", action="store_true", help="also print each trial's F1 per row")
    a = ap.parse_args()
    files = sorted(a.dir.glob("*_truth.csv"))
    if a.trials:
        want = set(a.trials.split(","))
        files = [f for f in files if f.name[: -len("_truth.csv")] in want]
    if not files:
        raise SystemExit(f"no *_truth.csv in {a.dir}")
    labels, published, gyro = [], [], []
    detectors = ["Still shoe", "Still ared", "Still amvd", "Still mbgtd"]
    for f in files:
        header = f.open().readline().strip().split(",")
        cols = [header.index("Still vicon")] + [header.index(d) for d in detectors if d in header]
        t = np.loadtxt(f, delimiter=",", skiprows=1, usecols=cols, ndmin=2) > 0.5
        labels.append(t[:, 0])
        published.append({d: t[:, 1 + i] for i, d in enumerate(d for d in detectors if d in header)})
        imu = f.with_name(f.name[: -len("_truth.csv")] + "_imu.csv")
        g = np.loadtxt(imu, delimiter=",", skiprows=1, usecols=(1, 2, 3)) if imu.exists() else None
        gyro.append(None if g is None else np.linalg.norm(g, axis=1)[: len(t)])
    print(f"{len(labels)} trials; label runs of at most 5 samples: "
          f"{np.mean([np.mean(np.diff(np.flatnonzero(np.diff(s.astype(int)))) <= 5) for s in labels]):.2f}")
    print("transform                      mean F1   mean false still")
    rows = [(f"delayed {k} samples ({k * 5} ms)", lambda s, k=k: delayed(s, k)) for k in (1, 2, 4, 10, 20)]
    rows += [(f"median over {w} samples", lambda s, w=w: median(s, w)) for w in (5, 11, 21)]
    rows += [(f"eroded by {k} samples", lambda s, k=k: eroded(s, k)) for k in (1, 2, 4, 10)]
    rows += [(f"behind look-ahead {n}", lambda s, n=n: behind_lookahead(s, n)) for n in (4, 8, 16, 24)]
    rows += [(f"behind opening look-ahead {n}", lambda s, n=n: opened(s, n)) for n in (2, 4, 8, 16, 24)]
    rows += [("median 5, look-ahead 16", lambda s: behind_lookahead(median(s, 5), 16))]

    def show(name, r):
        extra = "  " + " ".join(f"{x:.2f}" for x in r[:, 0]) if a.per_trial else ""
        print(f"{name:<30} {r[:, 0].mean():7.3f}   {100 * r[:, 1].mean():6.2f} %{extra}")

    for name, fn in rows:
        show(name, np.array([f1_false_still(fn(s), s) for s in labels]))
    for d in detectors:
        if all(d in p for p in published):
            show(f"published {d[6:].upper()} (tuned)", np.array([f1_false_still(p[d], s) for p, s in zip(published, labels)]))
    if all(g is not None for g in gyro):
        show("oracle |w| threshold, <=2 %", np.array([oracle_gyro_threshold(g, s) for g, s in zip(gyro, labels)]))


if __name__ == "__main__":
    main()
