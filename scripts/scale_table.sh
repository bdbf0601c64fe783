#!/usr/bin/env bash
# Whole-process speed and peak memory against objects per frame (issue 13's table):
#   scripts/scale_table.sh [BACKEND]     (BACKEND: cpu (default), auto, gpu)
# One synthetic pan sequence per density (`homview synth --density N`, 1280x720, 60 frames, seed
# 1001, held out), tracked offline by `homview track`; prints its summary line (fps, per-stage
# ms) and the peak resident memory from /usr/bin/time. Sequences are made once under
# $HOMVIEW_SCALE (default /tmp/homview-scale).
set -euo pipefail
cd "$(dirname "$0")/.."
backend=${1:-cpu}
bin=${HOMVIEW_BIN:-target/release/homview}
root=${HOMVIEW_SCALE:-/tmp/homview-scale}
mkdir -p "$root"
for n in 100 500 1000 2000 5000; do
  d="$root/d$n"
  [ -d "$d/pan-s1001" ] || $bin synth --preset pan --seed 1001 --frames 60 --size 1280x720 --density $n --out "$d" >/dev/null
  out=$(mktemp -d)
  /usr/bin/time -f "peak %M KB" $bin --backend "$backend" track "$d/pan-s1001" --out-dir "$out" --force 2>"$out/err" | sed "s/^/density $n: /"
  grep "peak" "$out/err" | sed "s/^/density $n: /"
  dets=$(wc -l < "$d/pan-s1001/det/det.txt")
  gt=$(wc -l < "$d/pan-s1001/gt/gt.txt")
  echo "density $n: $((gt / 60)) ground-truth objects and $((dets / 60)) detections per frame"
  $bin eval --gt-root "$d" --res-dir "$out" | grep '^pan' | sed "s/^/density $n: /"
  rm -rf "$out"
done
