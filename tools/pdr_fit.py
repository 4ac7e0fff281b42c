#!/usr/bin/env python3
"""Fit Weinberg's step-length constant K (`pdr.weinberg_k`) on the hand-held recordings.

Runs every `../shared/data/ipin_handheld/*_imu.csv` with `mount = "hand"`, K = 1 and no speed
bound, so each step's `step_len_m` column is its Weinberg factor (a_max - a_min)^(1/4). For each
recording the factors between the first and the last landmark sum to F; the route (the sum of the
distances between consecutive landmarks) is R. K = sum(R) / sum(F).

Cross-validation over whole routes: each of the 12 routes (both its repetitions, recorded with
two phones) is left out in turn, K is fitted on the other 11 and the left-out walks' route length
is predicted; the mean and largest absolute route-length error are printed. The landmark RMSE
(tools/handheld_score.py) is not used here.

Usage: tools/pdr_fit.py [--bin target/release/ins-cli] [--data DIR]
"""
import argparse
import glob
import math
import os
import subprocess
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def truth(path):
    with open(path) as fh:
        next(fh)
        return [tuple(float(x) for x in line.split(",")[:3]) for line in fh if line.strip()]


def factors(binary, imu, cfg, tmp):
    traj = os.path.join(tmp, "t.csv")
    subprocess.run([binary, "replay", imu, "--out", traj, "--config", cfg, "--quiet"], check=True,
                   stdout=subprocess.DEVNULL)
    with open(traj) as fh:
        head = next(fh).strip().split(",")
        it, il = head.index("time_s"), head.index("step_len_m")
        return [(float(r[it]), float(r[il])) for r in (line.split(",") for line in fh) if float(r[il]) > 0]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "ins-cli"))
    ap.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data", "ipin_handheld"))
    a = ap.parse_args()
    recs = []
    with tempfile.TemporaryDirectory() as tmp:
        cfg = os.path.join(tmp, "k1.toml")
        with open(cfg, "w") as fh:
            fh.write('mount = "hand"\n[pdr]\nweinberg_k = 1.0\n')
        for imu in sorted(glob.glob(os.path.join(a.data, "*_imu.csv"))):
            t = truth(imu.replace("_imu.csv", "_truth.csv"))
            route = sum(math.dist(p[1:], q[1:]) for p, q in zip(t, t[1:]))
            f = sum(l for (ts, l) in factors(a.bin, imu, cfg, tmp) if t[0][0] <= ts <= t[-1][0])
            name = os.path.basename(imu)[: -len("_imu.csv")]
            recs.append((name, name.split("_")[0], route, f))
            print(f"{name:15s} route {route:6.1f} m  sum of factors {f:7.2f}  K alone {route / f:.4f}", flush=True)
    routes = sorted({r[1] for r in recs})
    errs = []
    for rt in routes:
        train = [r for r in recs if r[1] != rt]
        k = sum(r[2] for r in train) / sum(r[3] for r in train)
        for r in recs:
            if r[1] == rt:
                e = (k * r[3] - r[2]) / r[2]
                errs.append(abs(e))
                print(f"  leave out {rt}: K {k:.4f}  {r[0]} route error {100 * e:+.1f} %")
    k_all = sum(r[2] for r in recs) / sum(r[3] for r in recs)
    print(f"cross-validated route-length error over {len(routes)} routes: mean {100 * sum(errs) / len(errs):.2f} %, "
          f"largest {100 * max(errs):.2f} %")
    print(f"K fitted on all {len(recs)} recordings: {k_all:.4f}  ([pdr] weinberg_k = {k_all:.3f})")


if __name__ == "__main__":
    main()
