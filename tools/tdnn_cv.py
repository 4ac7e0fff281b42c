#!/usr/bin/env python3
"""Cross-validated pyshoe accuracy of a TDNN motion-state detector driving the
error-state filter: every trial is evaluated with a network that never saw it.

The 40 trials of DATA, sorted by name, are split into FOLDS folds (trial i goes
to fold i % FOLDS, which spreads the five recording days over the folds). For
each fold, `ins-cli train` fits a network on the other trials (of those, every
8th by name is its validation set for early stopping, `--division recordings`)
and `ins-cli eval` runs the filter with that network on the held-out fold's
trials at every operating point of the grid (by default `ann.boundary` x
`detector.lookahead`; any configuration keys with `--grid`). Two figures come
out:

* per grid point, the cross-validated mean ARMSE-2D over all trials (one fixed
  operating point for all folds: the best of these is chosen on all 40 trials,
  i.e. it is optimistic);
* the nested figure: for each fold, the operating point with the lowest mean
  ARMSE-2D over the *other* folds' held-out trials (evaluated with their own
  networks) is applied to it, so neither its network nor its operating point
  has seen its trials. This is the honest figure.

usage (from the repository root, after `cargo build --release -p ins-cli`):
  python3 tools/tdnn_cv.py --bin $CARGO_TARGET_DIR/release/ins-cli --work /tmp/cv \\
      --labels "Still shoe" --grid ann.boundary=-0.2,0,0.2,0.4 --grid detector.lookahead=4,8,12

Standard library only; models, configurations and per-fold JSON stay in WORK. A
fold's network is trained again only when its training command changed (a
second run with other `--grid` or `--detector` values reuses the models).
"""

import argparse
import json
import os
import shlex
import subprocess
import sys

# The training command of models/README.md (labels, split and output aside).
DEFAULT_TRAIN = (
    "--channels gyr_norm,acc_norm,gyr_absmax,acc_dev --model-rate 100 --delays 0:40 "
    "--output-transfer tansig --epochs 60 --max-fail 15 --learning-rate 0.001 --seed 2"
)
KIND = {"2017-11-22": "walking", "2017-11-27": "running", "2017-12-15": "walk+run",
        "2018-02-09": "very slow", "2018-02-22": "slow"}


def split_key(item, option):
    """`table.key=value` (value in TOML syntax) as (table, key, value)."""
    key, sep, value = item.partition("=")
    table, dot, field = key.rpartition(".")
    if not sep or not dot or not field:
        sys.exit(f"tdnn_cv.py: {option} {item!r}: expected table.key=value")
    return table, field, value


def write_config(path, values):
    """A configuration of `mode = "eskf"` and `(table, key, value)` triples."""
    tables = {}
    for table, field, value in values:
        tables.setdefault(table, []).append(f"{field} = {value}")
    text = 'mode = "eskf"\n'
    for t, lines in tables.items():
        text += f"[{t}]\n" + "".join(f"{line}\n" for line in lines)
    with open(path, "w") as f:
        f.write(text)


def run(cmd, quiet=True):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"tdnn_cv.py: {shlex.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
    return r.stdout


def mean(xs):
    return sum(xs) / len(xs)


def by_kind(per_trial):
    groups = {}
    for name, v in sorted(per_trial.items()):
        groups.setdefault(KIND.get(name[:10], "other"), []).append(v)
    return " ".join(f"{k} {mean(v):.3f}" for k, v in groups.items())


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bin", default="target/release/ins-cli")
    p.add_argument("--data", default="../shared/data/pyshoe_vicon")
    p.add_argument("--work", required=True, help="folder for models, configs and results")
    p.add_argument("--folds", type=int, default=5)
    p.add_argument("--labels", default="Still shoe")
    p.add_argument("--train-args", default=DEFAULT_TRAIN,
                   help="further `ins-cli train` options (default: those of models/README.md)")
    p.add_argument("--detector", default="ann", help="eskf.detector: ann or ann-sillystatus")
    p.add_argument("--grid", action="append", default=[], metavar="TABLE.KEY=V1,V2,...",
                   help="a grid axis (values in TOML syntax; default ann.boundary=-0.2,0,0.2,0.4 and "
                   "detector.lookahead=4,8,12, each replaced when given)")
    p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="extra configuration value for every evaluation, e.g. detector.lookahead_rule='\"open\"'")
    p.add_argument("--eval-truth-column", default="Still shoe", help="label the F1 is scored against")
    a = p.parse_args()

    data = os.path.abspath(a.data)
    work = os.path.abspath(a.work)
    os.makedirs(work, exist_ok=True)
    trials = sorted(f[: -len("_imu.csv")] for f in os.listdir(data) if f.endswith("_imu.csv"))
    if not trials:
        sys.exit(f"tdnn_cv.py: no *_imu.csv in {data}")
    folds = [[t for i, t in enumerate(trials) if i % a.folds == k] for k in range(a.folds)]
    axes = {"ann.boundary": "-0.2,0,0.2,0.4", "detector.lookahead": "4,8,12"}
    for item in a.grid:
        table, field, values = split_key(item, "--grid")
        axes[f"{table}.{field}"] = values
    names = list(axes)
    grid = [()]
    for n in names:
        grid = [g + (v,) for g in grid for v in axes[n].split(",")]
    fixed = [split_key(item, "--set") for item in a.set]
    label = " ".join(n.rpartition(".")[2] for n in names)
    published = os.path.join(data, "pyshoe_published_errors.json")

    armse = {g: {} for g in grid}  # grid point -> trial -> ARMSE-2D
    f1 = {g: {} for g in grid}
    fold_of = {}
    for k, held in enumerate(folds):
        rest = [t for t in trials if t not in held]
        val = rest[::8]
        model = os.path.join(work, f"fold{k}.npz")
        print(f"fold {k}: test {','.join(held)}\n        validation {','.join(val)}", flush=True)
        train = [a.bin, "train", data, "--labels", a.labels, *shlex.split(a.train_args),
                 "--division", "recordings", "--validation", ",".join(val), "--test", ",".join(held),
                 "--name", f"cv-fold{k}", "-o", model, "--report", os.path.join(work, f"fold{k}.train-report.json")]
        stamp = os.path.join(work, f"fold{k}.train-command")
        if not (os.path.exists(model) and os.path.exists(stamp) and open(stamp).read() == shlex.join(train)):
            run(train)
            with open(stamp, "w") as f:
                f.write(shlex.join(train))
        folder = os.path.join(work, f"fold{k}")
        os.makedirs(folder, exist_ok=True)
        links = [f"{t}_{s}.csv" for t in held for s in ("imu", "truth")]
        if os.path.exists(published):
            links.append("pyshoe_published_errors.json")
        for f in links:
            dst = os.path.join(folder, f)
            if not os.path.lexists(dst):
                os.symlink(os.path.join(data, f), dst)
        for t in held:
            fold_of[t] = k
        for g in grid:
            cfg = os.path.join(work, f"fold{k}_grid.toml")
            values = [("ann", "model", json.dumps(model)), ("eskf", "detector", json.dumps(a.detector))]
            values += [(*n.rsplit(".", 1), v) for n, v in zip(names, g)] + fixed
            write_config(cfg, values)
            out = os.path.join(work, f"fold{k}_grid.json")
            run([a.bin, "eval", folder, "--config", cfg, "--truth-column", a.eval_truth_column, "--json", out])
            for r in json.load(open(out))["results"]:
                armse[g][r["name"]] = r["armse"]["armse_2d_m"]
                f1[g][r["name"]] = r["detector"]["f1"]

    print(f"\nfixed operating point, all {len(trials)} trials (cross-validated networks), "
          f"eskf.detector {a.detector} {' '.join(a.set)}:")
    print(f"{label}  ARMSE-2D  F1   per motion type")
    for g in grid:
        print(f"{' '.join(g)}  {mean(list(armse[g].values())):.3f}  {mean(list(f1[g].values())):.3f}  "
              f"{by_kind(armse[g])}")

    nested = {}
    print("\nnested: operating point of each fold chosen on the other folds' held-out trials")
    for k, held in enumerate(folds):
        def others(g):
            return mean([v for t, v in armse[g].items() if fold_of[t] != k])
        best = min(grid, key=others)
        for t in held:
            nested[t] = armse[best][t]
        print(f"fold {k}: {label} {' '.join(best)} (others {others(best):.3f}) -> "
              f"fold mean {mean([armse[best][t] for t in held]):.3f}")
    print(f"nested mean ARMSE-2D over {len(nested)} trials: {mean(list(nested.values())):.3f} | {by_kind(nested)}")
    with open(os.path.join(work, f"cv-{a.detector}.json"), "w") as f:
        json.dump({"labels": a.labels, "train_args": a.train_args, "detector": a.detector, "set": a.set,
                   "folds": folds, "grid": names, "armse_2d_m": {",".join(g): v for g, v in armse.items()},
                   "f1": {",".join(g): v for g, v in f1.items()}, "nested_armse_2d_m": nested}, f, indent=1)


if __name__ == "__main__":
    main()
