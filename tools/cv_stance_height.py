#!/usr/bin/env python3
"""Cross-validate the stance-height rule (`eskf.filter.stance_height`) over
whole recordings: the 40 pyshoe VICON trials and the two x-io loops.

Each grid point is one `ins-cli eval` of all 42 recordings with
`[eskf.filter.stance_height]` set; the loss of a recording is its 3D error
(pyshoe: ARMSE-3D, causal; x-io: closed-loop error 3D). The 42 recordings
are split into K folds (whole recordings, a seeded shuffle: `--seed`, 18 by
default); each fold is scored with the grid point that minimises the mean
loss of the other folds, so no fold is scored with parameters chosen on it.
Printed: per fold the choice, and the cross-validated figures beside the
in-sample best and the rule off.

    cargo build --release -p ins-cli
    python3 tools/cv_stance_height.py --bin target/release/ins-cli

Pure Python (no numpy).
"""

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile

GATES_M = [0.02, 0.04, 0.06, 0.08, 0.10, 0.12]
# sigma_m is a fixed value (0.01 m) since 2026-12-25: 0.003-0.03 m moved no
# figure by more than 0.0002 m (docs/navigation.md)
SIGMAS_M = [0.01]


def evaluate(binary, data, enabled, gate, sigma, tmp):
    cfg = os.path.join(tmp, "cfg.toml")
    with open(cfg, "w") as f:
        f.write("[eskf.filter.stance_height]\n")
        f.write(f"enabled = {'true' if enabled else 'false'}\ngate_m = {gate}\n")
    out = os.path.join(tmp, "eval.json")
    subprocess.run(
        [binary, "eval", os.path.join(data, "pyshoe_vicon"), os.path.join(data, "xio_short_walk.csv"),
         os.path.join(data, "xio_long_walk.csv"), "--config", cfg, "--json", out],
        check=True, stdout=subprocess.DEVNULL)
    with open(out) as f:
        report = json.load(f)
    rec = {}
    for r in report["results"]:
        if r["armse"] is None:
            rec[r["name"]] = {"kind": "xio", "loss": r["loop_"]["loop_error_3d_m"],
                              "e2": r["loop_"]["loop_error_2d_m"], "e3": r["loop_"]["loop_error_3d_m"]}
        else:
            rec[r["name"]] = {"kind": "pyshoe", "loss": r["armse"]["armse_3d_m"],
                              "e2": r["armse"]["armse_2d_m"], "e3": r["armse"]["armse_3d_m"]}
    return rec


def summary(rows):
    py = [r for r in rows if r["kind"] == "pyshoe"]
    xio = {r["name"]: r for r in rows if r["kind"] == "xio"}
    mean = lambda v: sum(v) / len(v) if v else float("nan")
    return (mean([r["e2"] for r in py]), mean([r["e3"] for r in py]),
            {k: (v["e2"], v["e3"]) for k, v in sorted(xio.items())})


def fmt(s):
    p2, p3, x = s
    xs = ", ".join(f"{k} {a:.3f}/{b:.3f}" for k, (a, b) in x.items())
    return f"pyshoe ARMSE-2D {p2:.4f} m, 3D {p3:.4f} m; x-io 2D/3D: {xs}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="target/release/ins-cli")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--seed", type=int, default=18)
    args = ap.parse_args()
    grid = [(g, s) for g in GATES_M for s in SIGMAS_M]
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        results["off"] = evaluate(args.bin, args.data, False, 0.08, 0.01, tmp)
        for g, s in grid:
            results[(g, s)] = evaluate(args.bin, args.data, True, g, s, tmp)
            print(f"gate {g:.2f} m sigma {s:.3f} m: {fmt(summary(list({'name': n, **v} for n, v in results[(g, s)].items())))}",
                  file=sys.stderr)
    names = sorted(results["off"])
    order = names[:]
    random.Random(args.seed).shuffle(order)
    folds = [order[k::args.folds] for k in range(args.folds)]
    held_out = []
    for k, fold in enumerate(folds):
        train = [n for n in names if n not in fold]
        best = min(grid, key=lambda p: sum(results[p][n]["loss"] for n in train) / len(train))
        held_out += [{"name": n, **results[best][n]} for n in fold]
        print(f"fold {k + 1} ({len(fold)} recordings, {sum(1 for n in fold if n.startswith('xio'))} x-io): "
              f"chosen gate {best[0]:.2f} m, sigma {best[1]:.3f} m")
    insample = min(grid, key=lambda p: sum(results[p][n]["loss"] for n in names))
    rows = lambda key: [{"name": n, **results[key][n]} for n in names]
    print(f"cross-validated ({args.folds} folds, seed {args.seed}): {fmt(summary(held_out))}")
    print(f"in-sample best (gate {insample[0]:.2f} m, sigma {insample[1]:.3f} m): {fmt(summary(rows(insample)))}")
    print(f"rule off: {fmt(summary(rows('off')))}")


if __name__ == "__main__":
    main()
