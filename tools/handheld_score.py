#!/usr/bin/env python3
"""Score the hand-held recordings of ../shared/data/ipin_handheld with the independent evaluator.

For every recording: `ins-cli replay FILE --out TRAJ [EXTRA ARGS]`, then
`../shared/tools/ins_eval.py points TRAJ TRUTH` (RMSE at the surveyed landmarks after a 2D rigid
fit). Prints per recording the RMSE, the route length (the sum of the distances between
consecutive landmarks), RMSE as % of the route, the mount the run chose and its steps; then the
mean and the largest %. The issue's target: mean <= 3 %, none above 6 %.

Usage: tools/handheld_score.py [--bin target/release/ins-cli] [--data DIR] [--json OUT] [-- EXTRA...]
Needs numpy (for ins_eval.py) in the Python that runs it.
"""
import argparse
import glob
import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def route_length(truth):
    with open(truth) as fh:
        next(fh)
        pts = [tuple(float(x) for x in line.split(",")[1:3]) for line in fh if line.strip()]
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))


def score(binary, imu, extra, tmp):
    name = os.path.basename(imu)[: -len("_imu.csv")]
    truth = imu.replace("_imu.csv", "_truth.csv")
    traj = os.path.join(tmp, name + ".csv")
    summ = os.path.join(tmp, name + ".json")
    subprocess.run([binary, "replay", imu, "--out", traj, "--summary", summ, "--quiet", *extra],
                   check=True, stdout=subprocess.DEVNULL)
    ev = subprocess.run([sys.executable, os.path.join(ROOT, "..", "shared", "tools", "ins_eval.py"),
                         "points", traj, truth], check=True, capture_output=True, text=True)
    pts = json.loads(ev.stdout)
    with open(summ) as fh:
        eng = json.load(fh)["engine"]
    route = route_length(truth)
    return {"name": name, "rmse_m": pts["rmse_m"], "route_m": round(route, 2),
            "percent": round(100 * pts["rmse_m"] / route, 2), "mount": eng.get("mount"),
            "steps": eng.get("steps"), "speed_bounded": eng.get("speed_bounded")}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "ins-cli"))
    ap.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data", "ipin_handheld"))
    ap.add_argument("--json", help="write the per-recording results here")
    ap.add_argument("extra", nargs="*", help="extra arguments for ins-cli replay (after --)")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for imu in sorted(glob.glob(os.path.join(a.data, "*_imu.csv"))):
            r = score(a.bin, imu, a.extra, tmp)
            rows.append(r)
            print(f"{r['name']:15s} rmse {r['rmse_m']:7.3f} m  route {r['route_m']:6.1f} m  "
                  f"{r['percent']:5.2f} %  mount {r['mount']}  steps {r['steps']}", flush=True)
    pct = [r["percent"] for r in rows]
    mean = sum(pct) / len(pct)
    print(f"mean {mean:.2f} % of the route (target <= 3 %), largest {max(pct):.2f} % (target <= 6 %), "
          f"mean RMSE {sum(r['rmse_m'] for r in rows) / len(rows):.3f} m over {len(rows)} recordings")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"recordings": rows, "mean_percent": round(mean, 3), "max_percent": max(pct)}, fh, indent=1)


if __name__ == "__main__":
    main()
