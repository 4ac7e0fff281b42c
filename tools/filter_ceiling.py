#!/usr/bin/env python3
"""The ceiling of our filter and smoother with pyshoe's per-trial tuned labels.

Runs `ins-cli eval DIR --still-from COLUMN --config T --json J` for settings of
the filter keys (each setting a TOML of only the keys it changes, written to a
temporary folder) and prints, per setting, the 40-trial mean ARMSE-2D causal /
smoothed, the same with the least-squares heading (`armse_2d_fitted_heading_m`)
and the causal means per trial type (docs/navigation.md, "The filter's ceiling
with pyshoe's labels").

usage:
  tools/filter_ceiling.py [--bin B] [--data DIR] [--column C] [--base 'K=V ...'] oat
      one key at a time around the base setting (the defaults, or --base)
  tools/filter_ceiling.py ... descent [--objective causal|smoothed] [--rounds N]
      coordinate descent over the keys of DESCENT_KEYS from the base setting:
      each round tries every key's candidate values with the others held and
      keeps the best; stops when a round changes nothing
  tools/filter_ceiling.py ... screen [K=V ...]
      per setting (default: the one-at-a-time list) the labelled means beside
      tools/accuracy.sh's line with our own detector (every target of issue #7)
  tools/filter_ceiling.py ... random [--objective O] [--draws N] [--seed S]
      N draws around the base setting moving several keys at once (a check
      that the descent's optimum is not a coordinate-wise artefact)
  tools/filter_ceiling.py ... point [K=V ...]
      one setting (on top of --base); with --oracle also the per-trial best
      of the four tuned label columns; with --toml FILE the setting as a TOML
      for `--config` (e.g. tools/accuracy.sh BIN --config FILE)
K is the dotted key (eskf.filter.acc_noise), V a number, true/false or a
string. Standard library only; each eval takes ~0.6 s.
"""
import argparse
import collections
import json
import os
import re
import subprocess
import sys
import tempfile

KIND = {"2017-11-22": "walk", "2017-11-27": "run", "2017-12-15": "walk+run",
        "2018-02-09": "v.slow", "2018-02-22": "slow"}
LABELS = ["Still shoe", "Still ared", "Still amvd", "Still mbgtd"]

# one key at a time: (key, values); the defaults of crates/ins-core/src/config.rs
# (the keys that became fixed values on 2026-12-25 are no longer swept here;
# their one-at-a-time ablation is docs/notes/2026-12-25-rules.md)
OAT = [
    ("eskf.filter.acc_noise", [0.035, 0.1, 0.2, 0.3, 0.7, 1.0]),
    ("eskf.filter.gyr_noise", [6e-4, 2e-3, 5e-3, 0.02, 0.05]),
    ("eskf.filter.acc_bias_walk", [0.0, 1e-5, 1e-3, 1e-2]),
    ("eskf.filter.gyr_bias_walk", [0.0, 1e-6, 1e-4, 1e-3]),
    ("eskf.filter.zupt_sigma", [0.003, 0.005, 0.02, 0.03, 0.05]),
    ("eskf.zupt_statistic_ref", [0.0, 1e3, 1e4, 1e5]),
    ("eskf.filter.zaru", [False]),
    ("eskf.filter.zaru_sigma", [0.001, 0.002, 0.01, 0.02, 0.05]),
    ("eskf.filter.init_acc_bias_sigma", [0.0, 0.01, 0.1, 0.2]),
    ("eskf.filter.init_gyr_bias_sigma", [0.0, 2e-4, 5e-4, 5e-3, 0.01]),
    ("eskf.startup_s", [0.1, 0.25, 0.5, 2.0]),
    ("calibration.startup_gyro_bias", ["any-window", "zero"]),
    ("calibration.soft", [False]),
    ("filters.gyro_lowpass.alpha_still", [0.0, 0.5, 0.8, 0.95]),
    ("strapdown.gravity_mps2", [9.8029]),
]

# coordinate descent: the keys that matter (from the one-at-a-time table)
DESCENT_KEYS = [
    ("eskf.filter.acc_noise", [0.035, 0.07, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7]),
    ("eskf.filter.gyr_noise", [6e-4, 2e-3, 5e-3, 0.01, 0.015, 0.02, 0.03, 0.05]),
    ("eskf.filter.zupt_sigma", [0.003, 0.005, 0.007, 0.01, 0.015, 0.02, 0.03]),
    ("eskf.zupt_statistic_ref", [0.0, 300.0, 1e3, 3e3, 1e4, 3e4]),
    ("filters.gyro_lowpass.alpha_still", [0.0, 0.5, 0.8, 0.9]),
    ("eskf.filter.zaru", [True, False]),
    ("eskf.filter.zaru_sigma", [0.002, 0.005, 0.01, 0.02, 0.05]),
    ("eskf.filter.init_gyr_bias_sigma", [0.0, 2e-4, 5e-4, 2e-3, 5e-3]),
    ("eskf.filter.init_acc_bias_sigma", [0.0, 0.05, 0.1, 0.2]),
    ("eskf.filter.gyr_bias_walk", [0.0, 1e-6, 1e-5, 1e-4]),
    ("calibration.startup_gyro_bias", ["full-window", "zero"]),
    ("eskf.startup_s", [0.5, 1.0, 1.5, 2.0]),
]


def value(text):
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    try:
        return int(text) if text.lstrip("-").isdigit() else float(text)
    except ValueError:
        return text


def toml(setting):
    """A TOML of only the keys in `setting` ({dotted key: value})."""
    tables = collections.defaultdict(dict)
    setting = dict(setting)
    for key, v in setting.items():
        table, _, leaf = key.rpartition(".")
        tables[table][leaf] = v

    def fmt(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        return repr(float(v)) if isinstance(v, float) else str(v)

    out = []
    for table in sorted(tables):
        if table:
            out.append(f"[{table}]")
        out += [f"{leaf} = {fmt(v)}" for leaf, v in sorted(tables[table].items())]
        out.append("")
    return "\n".join(out)


class Runner:
    def __init__(self, args):
        self.bin, self.data, self.column = args.bin, args.data, args.column
        self.tmp = tempfile.mkdtemp(prefix="filter_ceiling_")
        self.cache = {}

    def results(self, setting, column=None):
        """Per-trial results of one setting ({name: result})."""
        column = self.column if column is None else column
        key = (json.dumps(setting, sort_keys=True), column)
        if key not in self.cache:
            cfg = os.path.join(self.tmp, "c.toml")
            out = os.path.join(self.tmp, "r.json")
            with open(cfg, "w") as f:
                f.write(toml(setting))
            cmd = [self.bin, "eval", self.data, "--config", cfg, "--json", out]
            if column:
                cmd += ["--still-from", column]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            with open(out) as f:
                self.cache[key] = {r["name"]: r for r in json.load(f)["results"]}
        return self.cache[key]

    def summary(self, setting, column=None):
        rows = self.results(setting, column).values()
        n = len(rows)
        s = {
            "causal": sum(r["armse"]["armse_2d_m"] for r in rows) / n,
            "smoothed": sum(r["armse_smoothed"]["armse_2d_m"] for r in rows) / n,
            "fit_c": sum(r["armse"]["armse_2d_fitted_heading_m"] for r in rows) / n,
            "fit_s": sum(r["armse_smoothed"]["armse_2d_fitted_heading_m"] for r in rows) / n,
        }
        for tag, field in (("types", "armse"), ("types_s", "armse_smoothed")):
            by = collections.defaultdict(list)
            for r in rows:
                by[KIND.get(r["name"][:10], "other")].append(r[field]["armse_2d_m"])
            s[tag] = {k: sum(v) / len(v) for k, v in by.items()}
        return s

    def targets(self, setting):
        """tools/accuracy.sh's line with our own detector, and whether every target is met
        (x-io short <= 0.040, long <= 0.150, hand <= 0.05, step and stop <= 0.10 m)."""
        key = json.dumps(setting, sort_keys=True)
        if ("acc", key) not in self.cache:
            cfg = os.path.join(self.tmp, "s.toml")
            with open(cfg, "w") as f:
                f.write(toml(setting))
            acc = os.path.join(os.path.dirname(os.path.abspath(__file__)), "accuracy.sh")
            out = subprocess.run([acc, self.bin, "--config", cfg], check=True,
                                 capture_output=True, text=True).stdout.strip()
            m = re.search(r"x-io short/long (\S+) (\S+) \| hand/step-and-stop (\S+) (?:\(NOT met\) )?(\S+)", out)
            xs, xl, hand, ss = (float(m.group(i)) for i in range(1, 5))
            self.cache[("acc", key)] = (out, xs <= 0.040 and xl <= 0.150 and hand <= 0.05 and ss <= 0.10)
        return self.cache[("acc", key)]

    def oracle(self, setting):
        """Per trial the best of the four tuned label columns: causal, smoothed."""
        per = [self.results(setting, c) for c in LABELS]
        names = per[0].keys()
        c = sum(min(p[n]["armse"]["armse_2d_m"] for p in per) for n in names) / len(names)
        s = sum(min(p[n]["armse_smoothed"]["armse_2d_m"] for p in per) for n in names) / len(names)
        return c, s


HEAD = f"{'setting':<46} {'causal':>7} {'smooth':>7} {'fit_c':>7} {'fit_s':>7}  " + " ".join(
    f"{k:>8}" for k in KIND.values())


def line(label, s):
    types = " ".join(f"{s['types'].get(k, float('nan')):8.4f}" for k in KIND.values())
    return (f"{label:<46} {s['causal']:7.4f} {s['smoothed']:7.4f} {s['fit_c']:7.4f} "
            f"{s['fit_s']:7.4f}  {types}")


def label_of(setting, base):
    d = {k: v for k, v in setting.items() if base.get(k, object()) != v}
    return " ".join(f"{k.split('.')[-1]}={v}" for k, v in d.items()) or "(base)"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--bin", default=os.path.join(here, "..", "target", "release", "ins-cli"))
    ap.add_argument("--data", default=os.path.join(here, "..", "..", "shared", "data", "pyshoe_vicon"))
    ap.add_argument("--column", default="Still shoe", help="label column ('' = our own detector)")
    ap.add_argument("--base", action="append", default=[], metavar="K=V",
                    help="a key of the base setting (repeat; or several separated by spaces)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("oat")
    sc = sub.add_parser("screen")
    sc.add_argument("kv", nargs="*", metavar="K=V", help="only these settings (default: the OAT list)")
    d = sub.add_parser("descent")
    d.add_argument("--objective", choices=["causal", "smoothed", "own"], default="causal",
                   help="own: our detector's causal pyshoe mean, only over settings that keep every "
                        "target (tools/accuracy.sh) and do not worsen the labelled causal mean")
    d.add_argument("--rounds", type=int, default=4)
    rn = sub.add_parser("random")
    rn.add_argument("--objective", choices=["causal", "smoothed"], default="causal")
    rn.add_argument("--draws", type=int, default=60)
    rn.add_argument("--seed", type=int, default=1)
    p = sub.add_parser("point")
    p.add_argument("kv", nargs="*", metavar="K=V")
    p.add_argument("--oracle", action="store_true")
    p.add_argument("--toml", metavar="FILE")
    args = ap.parse_args()
    run = Runner(args)
    base = dict((kv.split("=", 1)[0], value(kv.split("=", 1)[1]))
                for arg in args.base for kv in arg.split())
    print(f"# {os.path.basename(args.bin)} eval {args.data} --still-from {args.column!r}; "
          f"base: {label_of(base, {}) if base else 'defaults'}")
    print(HEAD)
    print(line("(base)", run.summary(base)))
    sys.stdout.flush()

    if args.cmd == "oat":
        for key, values in OAT:
            for v in values:
                s = dict(base, **{key: v})
                print(line(f"{key.split('.', 1)[-1]}={v}", run.summary(s)))
                sys.stdout.flush()

    elif args.cmd == "screen":
        # labelled means beside tools/accuracy.sh (our own detector: every target) per setting
        todo = ([[kv] for kv in args.kv] if args.kv else
                [[f"{k}={str(v).lower() if isinstance(v, bool) else v}"] for k, vs in OAT for v in vs])
        todo = [[]] + todo
        for kvs in todo:
            s = dict(base, **dict((kv.split("=", 1)[0], value(kv.split("=", 1)[1]))
                                  for arg in kvs for kv in arg.split()))
            summ = run.summary(s)
            out = run.targets(s)[0]
            own = run.summary(s, "")
            print(f"{label_of(s, base):<40} labels {summ['causal']:.4f} / {summ['smoothed']:.4f} | "
                  f"own {own['causal']:.4f} / {own['smoothed']:.4f} | {out}")
            sys.stdout.flush()

    elif args.cmd == "random":
        # a check of the descent's optimum: draws that move several keys at once, each key
        # with probability 0.3 to a neighbouring value of its DESCENT_KEYS grid
        import random
        rng = random.Random(args.seed)
        best = run.summary(base)[args.objective]
        found = dict(base)
        for _ in range(args.draws):
            s = dict(base)
            for key, values in DESCENT_KEYS:
                if rng.random() < 0.3:
                    cur = base.get(key)
                    i = values.index(cur) if cur in values else rng.randrange(len(values))
                    j = min(max(i + rng.choice([-1, 1]), 0), len(values) - 1)
                    s[key] = values[j]
            summ = run.summary(s)
            if summ[args.objective] < best - 1e-5:
                best, found = summ[args.objective], s
                print(line(label_of(s, base)[:46], summ))
                sys.stdout.flush()
        print(f"best of {args.draws} draws: {best:.4f}", label_of(found, base))

    elif args.cmd == "descent":
        lab0 = run.summary(base)["causal"]

        def score(s):
            if args.objective != "own":
                return run.summary(s)[args.objective]
            if run.summary(s)["causal"] > lab0 + 1e-9 or not run.targets(s)[1]:
                return float("inf")
            return run.summary(s, "")["causal"]

        cur = dict(base)
        best = score(cur)
        for rnd in range(args.rounds):
            changed = False
            for key, values in DESCENT_KEYS:
                for v in values:
                    if cur.get(key) == v:
                        continue
                    s = dict(cur, **{key: v})
                    f = score(s)
                    if f < best - 1e-5:
                        best, cur, changed = f, s, True
                print(line(f"r{rnd + 1} {key.split('.')[-1]} -> {cur.get(key, '(default)')}",
                           run.summary(cur)) + (f" | own {best:.4f}" if args.objective == "own" else ""))
                sys.stdout.flush()
            if not changed:
                break
        print("best:", " ".join(f"{k}={str(v).lower() if isinstance(v, bool) else v}"
                                for k, v in cur.items()))

    else:
        s = dict(base, **dict((kv.split("=", 1)[0], value(kv.split("=", 1)[1])) for kv in args.kv))
        summ = run.summary(s)
        print(line(label_of(s, base), summ))
        print(f"{'  ... smoothed per type':<78}" + " ".join(
            f"{summ['types_s'].get(k, float('nan')):8.4f}" for k in KIND.values()))
        if args.oracle:
            c, sm = run.oracle(s)
            print(f"best of the four tuned label columns per trial: causal {c:.4f}, smoothed {sm:.4f}")
        if args.toml:
            with open(args.toml, "w") as f:
                f.write(toml(s))


if __name__ == "__main__":
    main()
