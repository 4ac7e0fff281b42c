#!/usr/bin/env bash
# What the MCAP and rerun sinks cost: replay throughput without sinks, with
# --mcap, with --rrd, with both, and the file sizes; then `report` on the
# MCAP file. Numbers come from `ins-cli replay --summary` (samples_per_s =
# samples / (engine loop + sink drain), drops, waits, sizes).
#
#   bash benches/sinks.sh [RECORDING] [RUNS]
#
# Builds the release binary with the rerun feature (minutes the first time).
set -euo pipefail
cd "$(dirname "$0")/.."
input="${1:-../shared/data/xio_long_walk.csv}"
runs="${2:-3}"
cargo build --release --locked -p ins-cli --features rerun >&2
bin="${CARGO_TARGET_DIR:-target}/release/ins-cli"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

measure() { # name, extra args...
    local name="$1"; shift
    for k in $(seq "$runs"); do
        rm -f "$out/x.mcap" "$out/x.rrd"
        local t0 t1
        t0=$(date +%s.%N)
        "$bin" replay "$input" --quiet --summary "$out/$name-$k.json" "$@"
        t1=$(date +%s.%N)
        echo "$t0 $t1" > "$out/$name-$k.wall"
    done
    python3 - "$out" "$name" "$runs" <<'PY'
import json, statistics, sys
out, name, runs = sys.argv[1], sys.argv[2], int(sys.argv[3])
rows = []
for k in range(1, runs + 1):
    s = json.load(open(f"{out}/{name}-{k}.json"))
    t0, t1 = map(float, open(f"{out}/{name}-{k}.wall").read().split())
    rows.append((s, t1 - t0))
best = max(rows, key=lambda r: r[0]["samples_per_s"])
s = best[0]
sps = statistics.median(r[0]["samples_per_s"] for r in rows)
wall = statistics.median(r[1] for r in rows)
sinks = s.get("sinks", {})
extra = []
if "mcap" in sinks:
    m = sinks["mcap"]
    extra.append(f"mcap {m['bytes']/1e6:.2f} MB, {m['total_messages']} msgs, engine waited {m['producer_wait_s']:.3f} s")
if "rerun" in sinks:
    r = sinks["rerun"]
    extra.append(f"rrd {r['rrd_bytes']/1e6:.2f} MB, dropped {r['dropped_frames']} of {r['frames']} frames")
print(f"{name:10s} {s['samples_read']:7d} samples  median {sps:10.0f} samples/s  "
      f"(engine loop {s['engine_wall_s']:.3f} s + drain {s['sinks_finish_s']:.3f} s; process {wall:.2f} s)  " + "; ".join(extra))
PY
}

echo "input: $input, $runs runs each, median"
measure none
measure mcap --mcap "$out/x.mcap"
measure rrd --rrd "$out/x.rrd"
measure both --mcap "$out/x.mcap" --rrd "$out/x.rrd"
t0=$(date +%s.%N)
"$bin" report "$out/x.mcap" -o "$out/report" > /dev/null
t1=$(date +%s.%N)
python3 -c "import sys; print(f'report on the MCAP file: {float(sys.argv[2])-float(sys.argv[1]):.2f} s')" "$t0" "$t1"
du -b "$out"/report/* | awk '{printf "  %-40s %8d bytes\n", $2, $1}' | sed "s|$out/||"
