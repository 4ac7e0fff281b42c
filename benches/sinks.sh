#!/usr/bin/env bash
# What the MCAP and rerun sinks cost: replay throughput without sinks, with
# --mcap, with --rrd, with both, each against no sinks measured in the same
# run, and the file sizes; then `report` on the MCAP file. Numbers come from
# `ins-cli replay --summary` (samples_per_s = samples / (engine loop + sink
# drain), drops, waits, sizes). The configurations are interleaved (none,
# mcap, rrd, both, none, ...) so that a change in the machine's load hits
# them alike; medians over RUNS rounds. The load average is printed: on a
# shared machine the sinks' threads compete with everyone else's.
#
#   bash benches/sinks.sh [RECORDING] [RUNS]
#
# Builds the release binary with the rerun feature (minutes the first time),
# or runs the binary INS_CLI names (e.g. a copy of an older build, to compare
# two versions in the same minute). SINK_ARGS are added to every run with a
# sink (e.g. SINK_ARGS="--viz-rate 0": every channel at every sample).
set -euo pipefail
cd "$(dirname "$0")/.."
input="${1:-../shared/data/xio_long_walk.csv}"
runs="${2:-5}"
if [ -n "${INS_CLI:-}" ]; then
    bin="$INS_CLI"
else
    cargo build --release --locked -p ins-cli --features rerun >&2
    bin="${CARGO_TARGET_DIR:-target}/release/ins-cli"
fi
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

run_one() { # name, round, extra args...
    local name="$1" k="$2"; shift 2
    rm -f "$out/x.mcap" "$out/x.rrd"
    local t0 t1
    t0=$(date +%s.%N)
    # shellcheck disable=SC2086 # SINK_ARGS is a list of words
    if [ "$name" = none ]; then
        "$bin" replay "$input" --quiet --summary "$out/$name-$k.json" "$@"
    else
        "$bin" replay "$input" --quiet --summary "$out/$name-$k.json" "$@" ${SINK_ARGS:-}
    fi
    t1=$(date +%s.%N)
    echo "$t0 $t1" > "$out/$name-$k.wall"
    if [ -f "$out/x.mcap" ]; then cp "$out/x.mcap" "$out/keep.mcap"; fi
}

echo "input: $input; $runs interleaved rounds; sink options: ${SINK_ARGS:-(defaults)}; load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for k in $(seq "$runs"); do
    run_one none "$k"
    run_one mcap "$k" --mcap "$out/x.mcap"
    run_one rrd "$k" --rrd "$out/x.rrd"
    run_one both "$k" --mcap "$out/x.mcap" --rrd "$out/x.rrd"
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$out" "$runs" <<'PY'
import json, statistics, sys
out, runs = sys.argv[1], int(sys.argv[2])
med = {}
for name in ["none", "mcap", "rrd", "both"]:
    rows = []
    for k in range(1, runs + 1):
        s = json.load(open(f"{out}/{name}-{k}.json"))
        t0, t1 = map(float, open(f"{out}/{name}-{k}.wall").read().split())
        rows.append((s, t1 - t0))
    sps = statistics.median(r[0]["samples_per_s"] for r in rows)
    med[name] = sps
    wall = statistics.median(r[1] for r in rows)
    eng = statistics.median(r[0]["engine_wall_s"] for r in rows)
    drain = statistics.median(r[0]["sinks_finish_s"] for r in rows)
    s = rows[-1][0]
    sinks = s.get("sinks", {})
    extra = []
    if "mcap" in sinks:
        m = sinks["mcap"]
        waits = statistics.median(r[0]["sinks"]["mcap"]["producer_wait_s"] for r in rows)
        extra.append(f"mcap {m['bytes']/1e6:.2f} MB ({m['payload_bytes']/1e6:.1f} MB payload), "
                     f"{m['total_messages']} msgs, engine waited {waits:.3f} s")
    if "rerun" in sinks:
        r = sinks["rerun"]
        dropped = statistics.median(x[0]["sinks"]["rerun"]["dropped_frames"] for x in rows)
        extra.append(f"rrd {r['rrd_bytes']/1e6:.2f} MB, dropped {dropped:.0f} of {r['frames']} frames (median)"
                     + (f", {r['viz_logged']} 3D rows" if 'viz_logged' in r else ""))
    ratio = sps / med["none"]
    print(f"{name:5s} {s['samples_read']:7d} samples  median {sps:9.0f} samples/s  x{ratio:4.2f} of none  "
          f"(engine loop {eng:.3f} s + drain {drain:.3f} s; process {wall:.2f} s)  " + "; ".join(extra))
PY
t0=$(date +%s.%N)
"$bin" report "$out/keep.mcap" --out-dir "$out/report" > /dev/null
t1=$(date +%s.%N)
python3 -c "import sys; print(f'report on the MCAP file: {float(sys.argv[2])-float(sys.argv[1]):.2f} s (load {sys.argv[3]})')" "$t0" "$t1" "$(cut -d' ' -f1 /proc/loadavg)"
du -b "$out"/report/* | awk '{printf "  %-40s %8d bytes\n", $2, $1}' | sed "s|$out/||"
