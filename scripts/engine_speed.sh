#!/usr/bin/env bash
# Whole-process time of `homview --backend gpu track` (two sequences, --jobs 1) for two
# binaries side by side, alternating runs, best and median of N each: the speed check of the
# engine (issue 20). Usage: scripts/engine_speed.sh OLD_BIN NEW_BIN [RUNS] [BACKEND]
# (sequences from $HOMVIEW_RECORD_DATA, made by scripts/record_outputs.sh).
set -euo pipefail
old=${1:?usage: engine_speed.sh OLD_BIN NEW_BIN [RUNS] [BACKEND]}
new=${2:?usage: engine_speed.sh OLD_BIN NEW_BIN [RUNS] [BACKEND]}
runs=${3:-5}
backend=${4:-gpu}
data=${HOMVIEW_RECORD_DATA:-/tmp/homview-record-data}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for b in "$old" "$new"; do : > "$tmp/$(basename "$b").times"; done
for ((i = 0; i < runs; i++)); do
  for b in "$old" "$new"; do
    rm -rf "$tmp/out"
    s=$(date +%s.%N)
    "$b" --backend "$backend" track "$data/jerky-s3" "$data/pan-s4" --out-dir "$tmp/out" --jobs 1 >/dev/null 2>&1
    e=$(date +%s.%N)
    echo "$e - $s" | bc >> "$tmp/$(basename "$b").times"
  done
done
for b in "$old" "$new"; do
  sort -n "$tmp/$(basename "$b").times" | awk -v n="$b" '{a[NR]=$1} END {printf "%s: best %.3f s, median %.3f s (%d runs)\n", n, a[1], a[int((NR+1)/2)], NR}'
done
