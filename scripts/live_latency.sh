#!/usr/bin/env bash
# Live latency on the loopback interface: N synthetic 720p clips (about 100 objects a frame,
# 30 fps, H.264 in MPEG-TS) sent at their frame rate by ffmpeg over TCP to 127.0.0.1, tracked
# at once by one `homview track URL1 URL2 ...` process; prints each stream's frames arrived,
# tracked, dropped and latency p50 / p99 / max (arrival to rows written) from its --profile,
# over all frames and over the frames that arrived 2 s or more after the first.
#   scripts/live_latency.sh [STREAMS=2] [FRAMES=300] [track args...]
set -euo pipefail
cd "$(dirname "$0")/.."
streams=${1:-2}
frames=${2:-300}
shift $(( $# < 2 ? $# : 2 ))
bin=${HOMVIEW_BIN:-target/release/homview}
root=${HOMVIEW_LIVE_ROOT:-/tmp/homview-live}
mkdir -p "$root"
urls=(); ports=()
mkdir -p "$root/dets"
for k in $(seq 1 "$streams"); do
  seed=$((500 + k))
  seq="$root/pan-s$seed"
  if [ ! -f "$root/clip$k-$frames.ts" ]; then
    $bin synth --preset pan --seed $seed --frames "$frames" --size 1280x720 --density 100 --out "$root" --force >/dev/null
    ffmpeg -v error -y -framerate 30 -i "$seq/img1/%06d.jpg" -c:v libx264 -preset ultrafast -g 30 \
      -pix_fmt yuv420p -f mpegts "$root/clip$k-$frames.ts"
  fi
  cp "$seq/det/det.txt" "$root/dets/stream$k.txt"
  port=$((20000 + RANDOM % 20000))
  ports+=("$port"); urls+=("tcp://127.0.0.1:$port?listen")
done
$bin --backend cpu track "${urls[@]}" --det "$root/dets" --online --force --reconnect 1 \
  --out-dir "$root/out" --profile "$root/profile.json" "$@" 2>"$root/track.log" &
hv=$!
sleep 1
pids=()
for k in $(seq 1 "$streams"); do
  ffmpeg -v error -re -i "$root/clip$k-$frames.ts" -c copy -f mpegts "tcp://127.0.0.1:${ports[$((k-1))]}" &
  pids+=($!)
done
wait "${pids[@]}"
wait $hv
python3 - "$root/profile.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))["live"]
for name, s in sorted(p.items()):
    l, st = s["latency_ms"], s["latency_after_2s_ms"]
    print(f'{name}: arrived {s["frames_arrived"]} tracked {s["frames_tracked"]} dropped {s["frames_dropped"]} '
          f'latency p50 {l["p50"]:.0f} ms p99 {l["p99"]:.0f} ms max {l["max"]:.0f} ms; '
          f'after 2 s p50 {st["p50"]:.0f} p99 {st["p99"]:.0f} max {st["max"]:.0f} ms')
PY
