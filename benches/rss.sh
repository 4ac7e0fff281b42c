#!/usr/bin/env bash
# Maximum resident memory of `replay` and `eval` over a one-hour 400 Hz
# recording (1.44 million samples): the x-io short walk repeated with its
# time shifted, written to a temporary folder. The target is under 30 MB
# whatever the length (issue 20; docs/reliability.md, "Files and signals").
#
#   benches/rss.sh [path/to/ins-cli]      # default target/release/ins-cli
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/ins-cli}
DATA=${DATA:-../shared/data}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
# 400 Hz for 3600 s: the walk's samples re-timed at 1/400 s, repeated
awk -F, -v OFS=, -v n=1440000 '
  NR == 1 { print; next }
  { row[++m] = $0 }
  END {
    for (k = 0; k < n; k++) {
      split(row[k % m + 1], f, ",")
      f[1] = sprintf("%.4f", k / 400.0)
      line = f[1]
      for (i = 2; i <= length(f); i++) line = line "," f[i]
      print line
    }
  }' "$DATA/xio_short_walk.csv" > "$TMP/hour_imu.csv"
echo "recording: $(($(wc -l < "$TMP/hour_imu.csv") - 1)) samples, $(du -m "$TMP/hour_imu.csv" | cut -f1) MB"
rss() {
  local label=$1
  shift
  /usr/bin/time -v "$@" > /dev/null 2> "$TMP/time.txt" || { cat "$TMP/time.txt"; exit 1; }
  local kb wall
  kb=$(awk -F: '/Maximum resident set size/ { gsub(/ /, "", $2); print $2 }' "$TMP/time.txt")
  wall=$(awk '/Elapsed \(wall clock\)/ { print $NF }' "$TMP/time.txt")
  printf '%-34s max RSS %6.1f MB  wall %s\n' "$label" "$(echo "$kb / 1024" | bc -l)" "$wall"
}
rss "replay --out --summary" "$BIN" replay -q "$TMP/hour_imu.csv" --out "$TMP/traj.csv" --summary "$TMP/summary.json"
rss "replay --out --summary --mcap" "$BIN" replay -q "$TMP/hour_imu.csv" --out "$TMP/traj.csv" --summary "$TMP/summary.json" --mcap "$TMP/run.mcap"
rss "eval (no truth)" "$BIN" eval "$TMP/hour_imu.csv"
# a truth beside it: the trajectory of the replay itself as positions, still labels
awk -F, -v OFS=, 'NR == 1 { print "Time (s),X (m),Y (m),Z (m),Still vicon"; next } { print $1, $2, $3, $4, $12 }' \
  "$TMP/traj.csv" > "$TMP/hour_truth.csv"
rss "eval (with truth)" "$BIN" eval "$TMP/hour_imu.csv"
