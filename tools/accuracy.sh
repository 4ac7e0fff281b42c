#!/bin/bash
# Every accuracy target of issue #7 on one line, for comparing settings quickly:
#   pyshoe 40 trials mean ARMSE-2D (and the smoothed trajectory's), x-io short / long
#   closed-loop error, still in the hand 120 s / step and stop (seed 1), and the pyshoe
#   means per motion type (by recording date: 2017-11-22 walking, 2017-11-27 running,
#   2017-12-15 walking and running, 2018-02-09 very slow, 2018-02-22 slow).
# usage: tools/accuracy.sh [BIN] [ARGS...]   (BIN: a release ins-cli, default
#        target/release/ins-cli; ARGS, e.g. --config FILE, go to every command)
# Needs ../shared/data beside the repository and python3 (standard library only).
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-target/release/ins-cli}
[ $# -gt 0 ] && shift
D=../shared/data
[ -d "$D/pyshoe_vicon" ] || { echo "tools/accuracy.sh: $D/pyshoe_vicon not found" >&2; exit 2; }
j=$(mktemp /tmp/accuracy_XXXXXX.json)
trap 'rm -f "$j"' EXIT
"$B" eval "$D/pyshoe_vicon" "$@" --json "$j" >/dev/null
x=$("$B" eval "$D/xio_short_walk.csv" "$D/xio_long_walk.csv" "$@" | awk '$1 ~ /^xio_/ {printf "%s ", $4}')
# the figure after the mode column ("eskf"), then "NOT met" where it misses its target
e=$("$B" experiments --modes eskf "$@" | awk '/^ *case (II|III),/ {for (i = 1; i < NF; i++) if ($i == "eskf") {printf "%s%s ", $(i + 1), ($(NF - 1) == "NOT" ? " (NOT met)" : ""); break}}')
python3 - "$j" "$x" "$e" <<'PY'
import collections, json, sys
res = json.load(open(sys.argv[1]))
rows, tot = res["results"], res["totals"]
kind = {"2017-11-22": "walking", "2017-11-27": "running", "2017-12-15": "walk+run",
        "2018-02-09": "very slow", "2018-02-22": "slow"}
by = collections.defaultdict(list)
for r in rows:
    by[kind.get(r["name"][:10], "other")].append(r["armse"]["armse_2d_m"])
mean = sum(r["armse"]["armse_2d_m"] for r in rows) / len(rows)
sm = [r["armse_smoothed"]["armse_2d_m"] for r in rows if r.get("armse_smoothed")]
sm_txt = f" (smoothed {sum(sm) / len(sm):.3f})" if sm else ""
types = " ".join(f"{k} {sum(v) / len(v):.3f}" for k, v in by.items())
print(f"pyshoe {mean:.3f}{sm_txt} | x-io short/long {sys.argv[2].strip()} | "
      f"hand/step-and-stop {sys.argv[3].strip()} | {types}")
PY
