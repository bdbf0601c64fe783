#!/usr/bin/env bash
# Whole-process speed and peak memory against objects per frame:
#   scripts/scale_table.sh [BACKEND] [SCENE]     (BACKEND: cpu (default), auto, gpu;
#                                                 SCENE: moving (default) or crowd)
# moving (issue 13's table): one synthetic pan sequence per density (`homview synth --density N`,
#   1280x720, 60 frames, seed 1001, held out) at 100, 500, 1,000, 2,000 and 5,000 objects.
# crowd (issue 21's table): the dense static scene (`homview synth --crowd --density N`, jerky
#   flight, 1280x720, seed 2001, held out; 60 frames, 20 at 25,000) at 500, 2,000, 5,000 and
#   25,000 objects, every one detected every frame.
# Each sequence is tracked offline by `homview track`; prints its summary line (fps, per-stage
# ms), the peak resident memory from /usr/bin/time, and HOTA from `homview eval` where the
# evaluation (TrackEval's dense per-frame matching, refused past its memory bounds) finishes
# within $HOMVIEW_EVAL_TIMEOUT seconds (default 300). Sequences are made once under $HOMVIEW_SCALE (default /tmp/homview-scale).
set -euo pipefail
cd "$(dirname "$0")/.."
backend=${1:-cpu}
scene=${2:-moving}
bin=${HOMVIEW_BIN:-target/release/homview}
root=${HOMVIEW_SCALE:-/tmp/homview-scale}
eval_timeout=${HOMVIEW_EVAL_TIMEOUT:-300}
mkdir -p "$root"
case "$scene" in
  moving) densities="100 500 1000 2000 5000"; preset=pan; seed=1001; extra=""; name=pan-s1001 ;;
  crowd) densities="500 2000 5000 25000"; preset=jerky; seed=2001; extra="--crowd"; name=jerky-s2001-crowd ;;
  *) echo "scene: moving or crowd" >&2; exit 2 ;;
esac
for n in $densities; do
  frames=60
  [ "$n" -ge 25000 ] && frames=20
  d="$root/$scene-d$n"
  [ -d "$d/$name" ] || $bin synth --preset $preset --seed $seed --frames $frames --size 1280x720 --density "$n" $extra --out "$d" >/dev/null
  out=$(mktemp -d)
  /usr/bin/time -f "peak %M KB" $bin --backend "$backend" track "$d/$name" --out-dir "$out" --force 2>"$out/err" | sed "s/^/density $n: /"
  grep "peak" "$out/err" | sed "s/^/density $n: /"
  dets=$(wc -l < "$d/$name/det/det.txt")
  gt=$(wc -l < "$d/$name/gt/gt.txt")
  echo "density $n: $((gt / frames)) ground-truth objects and $((dets / frames)) detections per frame"
  if timeout "$eval_timeout" $bin eval --gt-root "$d" --res-dir "$out" > "$out/eval" 2>&1; then
    grep "^${name%%-*}" "$out/eval" | sed "s/^/density $n: /"
  else
    echo "density $n: no HOTA: $(tail -1 "$out/eval" | cut -c1-200) (or not within ${eval_timeout} s)"
  fi
  rm -rf "$out"
done
