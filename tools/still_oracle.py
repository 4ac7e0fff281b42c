#!/usr/bin/env python3
"""Oracle folders for `ins-cli eval --still-from Oracle` (docs/navigation.md,
"Walking stances: which decisions the gap is made of").

Writes a copy of a pyshoe-style folder (IMU files and the published-figures
file linked, truth files copied) whose truth files carry an extra column
`Oracle`: -1 (the engine's own detector) everywhere except where one class of
the default's still decisions is replaced by the truth label's value. The
default's decisions are the `still` column of `ins-cli eval DIR --trajectories
TRAJ`; stances are runs of label = 1. Classes (joined with '+'):

  missed    a label stance none of our stills overlaps: 1
  start     a label stance begins before our still that overlaps it: 1 there
  end       it ends after ours: 1 there
  gaps      moving samples between our pieces of one label stance: 1
  false     a still of ours that overlaps no label stance: 0
  trim      our still samples the label calls moving, in stills that overlap
            a label stance: 0 (trimstart / trimend / trimmid: only those
            before the label stance's start / after its end / inside)
  lab       the label itself
  pre, post only before / after `auto`'s switch (the first |w| > 250 deg/s
            or |a| > 2.5 g, the default's switch)
  fromT, untilT  only within [T_from, T_until) seconds
  none      nothing (the default run)

All -1 reproduces the default run exactly. An override before the switch
turns the pre-walk replay off for that trial (docs/navigation.md).

usage: tools/still_oracle.py OUT TRAJ MODE [--label "Still shoe"]
           [--data ../shared/data/pyshoe_vicon] [--only NAME_PART ...]
then:  ins-cli eval OUT --still-from Oracle
Standard library only.
"""
import argparse
import csv
import math
import os


def read(path):
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        return head, [row for row in r]


def runs(bits):
    out, s = [], None
    for i, b in enumerate(bits):
        if b and s is None:
            s = i
        if not b and s is not None:
            out.append((s, i))
            s = None
    if s is not None:
        out.append((s, len(bits)))
    return out


def oracle(mode, t, lab, ours, gyr, acc):
    n = len(lab)
    orc = [-1] * n
    ls, os_ = runs(lab), runs(ours)
    parts = mode.split("+")
    tmin, tmax = -math.inf, math.inf
    for p in parts:
        if p.startswith("from"):
            tmin = float(p[4:])
        elif p.startswith("until"):
            tmax = float(p[5:])
    switch = next((i for i in range(n) if gyr[i] > 250 or acc[i] > 2.5), n)
    pre, post = "pre" in parts, "post" in parts

    def inwin(i):
        return tmin <= t[i] < tmax and (not pre or i < switch) and (not post or i >= switch)

    def overlaps(a, b, segs):
        return [(s, e) for s, e in segs if s < b and e > a]

    for p in parts:
        if p == "lab":
            for i in range(n):
                if inwin(i):
                    orc[i] = lab[i]
        elif p == "missed":
            for s, e in ls:
                if not overlaps(s, e, os_):
                    for i in range(s, e):
                        if inwin(i):
                            orc[i] = 1
        elif p in ("start", "end", "gaps"):
            for s, e in ls:
                ov = overlaps(s, e, os_)
                if not ov:
                    continue
                a0, b0 = min(a for a, _ in ov), max(b for _, b in ov)
                span = {"start": range(s, a0), "end": range(b0, e), "gaps": range(a0, b0)}[p]
                for i in span:
                    if inwin(i):
                        orc[i] = 1
        elif p == "false":
            for a, b in os_:
                if not overlaps(a, b, ls):
                    for i in range(a, b):
                        if inwin(i):
                            orc[i] = 0
        elif p in ("trim", "trimstart", "trimend", "trimmid"):
            for a, b in os_:
                ov = overlaps(a, b, ls)
                if not ov:
                    continue
                s0, e0 = min(s for s, _ in ov), max(e for _, e in ov)
                for i in range(a, b):
                    if lab[i] or not inwin(i):
                        continue
                    where = "trimstart" if i < s0 else "trimend" if i >= e0 else "trimmid"
                    if p in ("trim", where):
                        orc[i] = 0
        elif p not in ("none", "pre", "post") and not p.startswith(("from", "until")):
            raise SystemExit(f"still_oracle: unknown class {p!r}")
    return orc


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("traj", help="folder of ins-cli eval --trajectories")
    ap.add_argument("mode")
    ap.add_argument("--label", default="Still shoe")
    ap.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "../../shared/data/pyshoe_vicon"))
    ap.add_argument("--only", nargs="*", default=[], help="apply the oracle only to trials whose name holds one of these")
    a = ap.parse_args()
    data = os.path.abspath(a.data)
    os.makedirs(a.out, exist_ok=True)
    for f in sorted(os.listdir(data)):
        dst = os.path.join(a.out, f)
        if not f.endswith("_truth.csv"):
            if not os.path.lexists(dst):
                os.symlink(os.path.join(data, f), dst)
            continue
        name = f[: -len("_truth.csv")]
        head, rows = read(os.path.join(data, f))
        lab = [int(float(r[head.index(a.label)]) > 0.5) for r in rows]
        orc = [-1] * len(rows)
        if not a.only or any(s in name for s in a.only):
            ih, imu = read(os.path.join(data, f"{name}_imu.csv"))
            col = lambda k: [float(r[k]) for r in imu]  # noqa: E731
            t = col(0)
            gyr = [math.sqrt(x * x + y * y + z * z) for x, y, z in zip(col(1), col(2), col(3))]
            acc = [math.sqrt(x * x + y * y + z * z) for x, y, z in zip(col(4), col(5), col(6))]
            th, tr = read(os.path.join(a.traj, f"{name}_traj.csv"))
            ours = [int(r[th.index("still")]) for r in tr][: len(rows)]
            ours += [0] * (len(rows) - len(ours))
            n = len(rows)
            orc = oracle(a.mode, t[:n], lab, ours, gyr[:n], acc[:n])
        with open(dst, "w", newline="") as g:
            w = csv.writer(g, lineterminator="\n")
            w.writerow(head + ["Oracle"])
            for r, o in zip(rows, orc):
                w.writerow(r + [o])


if __name__ == "__main__":
    main()
