#!/usr/bin/env python3
"""Issue 19's simulator checks of the hand-held navigation, with the real `ins-cli`.

- still in the hand, 120 s, seeds 1-10, `--tremor` 1, 3, 10: final horizontal and 3D distance
  from the start (target <= 0.05 m every run), and from the truth's final position (the
  simulated hand sways by millimetres);
- still on the table, 120 s, seeds 1-10 (target <= 0.005 m), the same two figures;
- Case V, continuous hand-held walking (`simulate fluent`, out and back), seeds 1-10: the final
  position against the truth's, 2D and 3D, as % of the truth's path (target <= 3 %).

Every run: `ins-cli simulate SCENARIO ... -o REC`, `ins-cli replay REC --out TRAJ --summary S
[EXTRA...]`; the mount the run chose is read from the summary. Prints each run, then the figures.

Seeds 1-10 were looked at while the hand-held rules were built; `--first-seed 11` scores seeds that
were not (11-20 with the default `--seeds 10`).

Usage: tools/sim_handheld.py [--bin target/debug/ins-cli] [--seeds 10] [--first-seed 1]
                             [--only still|table|fluent]
                             [-- EXTRA...]
"""
import argparse
import json
import math
import os
import subprocess
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def last_row(path, cols):
    with open(path) as fh:
        head = fh.readline().strip().split(",")
        last = None
        for line in fh:
            if line.strip():
                last = line
    vals = last.strip().split(",")
    return [float(vals[head.index(c)]) for c in cols]


def path_length(truth):
    with open(truth) as fh:
        head = fh.readline().strip().split(",")
        ie, inn, iu = head.index("pos_e_m"), head.index("pos_n_m"), head.index("pos_u_m")
        prev, total = None, 0.0
        for line in fh:
            v = line.strip().split(",")
            if len(v) < 3:
                continue
            p = (float(v[ie]), float(v[inn]), float(v[iu]))
            if prev is not None:
                total += math.dist(p[:2], prev[:2])
            prev = p
    return total


def run(binary, scenario, seed, sim_args, extra, tmp):
    rec = os.path.join(tmp, f"{scenario}_{seed}.txt")
    subprocess.run([binary, "simulate", scenario, "--seed", str(seed), "-o", rec, *sim_args],
                   check=True, capture_output=True)
    traj, summ = rec + ".traj.csv", rec + ".json"
    subprocess.run([binary, "replay", rec, "--out", traj, "--summary", summ, "--quiet", *extra],
                   check=True, stdout=subprocess.DEVNULL)
    est = last_row(traj, ["pos_e_m", "pos_n_m", "pos_u_m"])
    tru = last_row(rec + ".truth.csv", ["pos_e_m", "pos_n_m", "pos_u_m"])
    with open(summ) as fh:
        eng = json.load(fh)["engine"]
    d2 = math.dist(est[:2], tru[:2])
    d3 = math.dist(est, tru)
    o2, o3 = math.hypot(est[0], est[1]), math.dist(est, (0.0, 0.0, 0.0))
    return d2, d3, eng.get("mount"), eng.get("steps"), path_length(rec + ".truth.csv"), o2, o3


def standstill(label, seeds, rows, target_m):
    """Per seed and at worst: the distance from the start and from the truth's end."""
    for s, r in zip(seeds, rows):
        print(f"{label} seed {s:2d}: from the start {r[5]:.4f} m 2D, {r[6]:.4f} m 3D; "
              f"from the truth {r[0]:.4f} m 2D, {r[1]:.4f} m 3D; mount {r[2]}, steps {r[3]}", flush=True)
    print(f"{label}: largest from the start {max(r[5] for r in rows):.4f} m 2D, "
          f"{max(r[6] for r in rows):.4f} m 3D; from the truth {max(r[0] for r in rows):.4f} m 2D, "
          f"{max(r[1] for r in rows):.4f} m 3D (target <= {target_m} m)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "debug", "ins-cli"))
    ap.add_argument("--seeds", type=int, default=10, help="how many seeds")
    ap.add_argument("--first-seed", type=int, default=1, help="the first seed")
    ap.add_argument("--only", choices=["still", "table", "fluent"])
    ap.add_argument("extra", nargs="*", help="extra arguments for ins-cli replay (after --)")
    a = ap.parse_args()
    seeds = range(a.first_seed, a.first_seed + a.seeds)
    with tempfile.TemporaryDirectory() as tmp:
        if a.only in (None, "still"):
            for tremor in (1, 3, 10):
                rows = [run(a.bin, "hand", s, ["--duration", "120", "--tremor", str(tremor)], a.extra, tmp)
                        for s in seeds]
                standstill(f"hand tremor {tremor:2d}", seeds, rows, 0.05)
        if a.only in (None, "table"):
            rows = [run(a.bin, "table", s, ["--duration", "120"], a.extra, tmp) for s in seeds]
            standstill("table", seeds, rows, 0.005)
        if a.only in (None, "fluent"):
            rows = [run(a.bin, "fluent", s, [], a.extra, tmp) for s in seeds]
            for s, r in zip(seeds, rows):
                print(f"fluent seed {s:2d}: {r[0]:.2f} m 2D ({100 * r[0] / r[4]:.2f} %), {r[1]:.2f} m 3D "
                      f"({100 * r[1] / r[4]:.2f} %) of {r[4]:.1f} m, mount {r[2]}, steps {r[3]}", flush=True)
            p2 = [100 * r[0] / r[4] for r in rows]
            p3 = [100 * r[1] / r[4] for r in rows]
            print(f"fluent (Case V): mean {sum(p2) / len(p2):.2f} % 2D ({min(p2):.2f}-{max(p2):.2f}), "
                  f"{sum(p3) / len(p3):.2f} % 3D ({min(p3):.2f}-{max(p3):.2f}) of the path (target <= 3 %)")


if __name__ == "__main__":
    main()
