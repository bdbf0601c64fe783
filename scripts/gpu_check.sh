#!/usr/bin/env bash
# The GPU check: one command, at most ~5 minutes, for the day a machine with a real GPU is lent.
#   scripts/gpu_check.sh [OUT_DIR]
# For each case it tracks the same synthetic sequence(s) twice in turn, with `--backend gpu`
# (the adapter `homview info` names) and `--backend cpu` (the CPU twins), and prints, side by
# side: end-to-end fps, ms per frame per stage (from --profile), the GPU's submissions and
# readbacks per frame, and whether the two results files are byte-identical.
# Cases: one pan sequence at 1280x720, 1920x1080 and 3840x2160; 1, 4 and 8 streams of the
# 1280x720 one at once (--jobs N, one shared engine); the 2,000-object moving crowd.
# Where the only adapter is software (Mesa lavapipe, as on CI machines), every line says so:
# those figures check that the script works, not how fast a GPU is.
# Sequences are made once under $HOMVIEW_GPU_CHECK (default /tmp/homview-gpu-check); frames per
# sequence: $HOMVIEW_GPU_CHECK_FRAMES (default 40).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/homview-gpu-check-out}
root=${HOMVIEW_GPU_CHECK:-/tmp/homview-gpu-check}
frames=${HOMVIEW_GPU_CHECK_FRAMES:-40}
bin=${HOMVIEW_BIN:-target/release/homview}
[ -x "$bin" ] || cargo build --release --bin homview
mkdir -p "$root" "$out"
info=$("$bin" info 2>&1 || true)
adapter=$(printf '%s\n' "$info" | sed -n 's/^adapter: *//p' | head -1)
kind=$(printf '%s\n' "$info" | sed -n 's/^type: *//p' | head -1)
if [ -z "$adapter" ]; then
  echo "gpu_check: no GPU adapter found (homview info says: $info)" >&2
  exit 1
fi
label=""
if [ "$kind" = "Cpu" ]; then
  label=" [software Vulkan: checks the script, not a GPU's speed]"
fi
echo "adapter: $adapter ($kind)$label"
echo "cpu:     $(nproc) cores, $(sed -n 's/^model name\s*: //p' /proc/cpuinfo | head -1)"

synth() { # name preset size frames [extra...]: makes the sequence once, prints its folder
  local name=$1 preset=$2 size=$3 n=$4
  shift 4
  local d="$root/$name"
  [ -d "$d" ] || "$bin" synth --preset "$preset" --seed 1101 --frames "$n" --size "$size" "$@" --out "$d" >/dev/null
  local seq
  seq=$(find "$d" -mindepth 1 -maxdepth 1 -type d | head -1)
  echo "${seq%/}"
}

# One case: track SEQ... with each backend, print both lines and whether the results agree.
case_line() { # label jobs seq...
  local what=$1 jobs=$2
  shift 2
  local b rc=0
  for b in gpu cpu; do
    local o="$out/$what/$b"
    rm -rf "$o"
    mkdir -p "$o"
    local t0 t1
    t0=$(date +%s.%N)
    "$bin" --backend "$b" track "$@" --jobs "$jobs" --force --out-dir "$o" --profile "$o/profile.json" \
      >/dev/null 2>"$o/stderr" || { echo "$what $b: failed: $(tail -1 "$o/stderr")"; rc=1; continue; }
    t1=$(date +%s.%N)
    python3 - "$o/profile.json" "$what" "$b" "$t0" "$t1" "$label" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
what, b, t0, t1, label = sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5]), sys.argv[6]
seqs = p["sequences"].values()
frames = sum(s["frames"] for s in seqs)
ms = {k: sum(s["ms_per_frame"][k] * s["frames"] for s in seqs) / max(frames, 1)
      for k in ("decode_wait", "homography", "appearance", "hmf", "assign")}
gpu = p["process"].get("gpu")
counts = (f"; {gpu['submissions_per_frame']:.2f} submissions, {gpu['readbacks_per_frame']:.2f} readbacks a frame"
          if gpu else "")
name = "GPU " if b == "gpu" else "CPU twins"
tag = label if b == "gpu" else ""
print(f"{what:<24} {name:<9} {frames / (t1 - t0):7.1f} fps end to end; ms/frame decode wait "
      f"{ms['decode_wait']:.2f}, homography {ms['homography']:.2f}, appearance {ms['appearance']:.2f}, "
      f"hmf {ms['hmf']:.2f}, assign {ms['assign']:.2f}{counts}{tag}")
PY
  done
  local f same=1
  for f in "$out/$what/cpu"/*.txt; do
    cmp -s "$f" "$out/$what/gpu/$(basename "$f")" || same=0
  done
  if [ "$same" = 1 ]; then
    echo "$what: outputs equal (GPU and CPU twins, byte for byte)"
  else
    echo "$what: OUTPUTS DIFFER between the GPU and the CPU twins"
    rc=1
  fi
  return $rc
}

status=0
s720=$(synth pan720 pan 1280x720 "$frames")
s1080=$(synth pan1080 pan 1920x1080 "$frames")
s4k=$(synth pan4k pan 3840x2160 $((frames / 2)))
crowd=$(synth crowd2000 pan 1280x720 "$frames" --density 2000)
case_line "1280x720" 1 "$s720" || status=1
case_line "1920x1080" 1 "$s1080" || status=1
case_line "3840x2160" 1 "$s4k" || status=1
# Several streams: copies of the 1280x720 sequence under other names, tracked at once.
for k in $(seq 1 8); do
  c="$root/streams/pan720-$k"
  if [ ! -d "$c" ]; then
    mkdir -p "$(dirname "$c")"
    cp -r "$s720" "$c"
    sed -i "s/^name=.*/name=pan720-$k/" "$c/seqinfo.ini"
  fi
done
case_line "1 stream" 1 "$root/streams/pan720-1" || status=1
case_line "4 streams" 4 "$root"/streams/pan720-{1..4} || status=1
case_line "8 streams" 8 "$root"/streams/pan720-{1..8} || status=1
case_line "2,000 objects" 1 "$crowd" || status=1
exit $status
