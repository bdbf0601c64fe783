#!/usr/bin/env bash
# Records the outputs a refactor must leave byte-identical: `homview track` (CPU twins and the
# default backend), `homview fhe` (offline and online), the live `Tracker::step` path
# (examples/online_dump.rs), `homview homography --json` and `homview eval --json`.
# Usage: scripts/record_outputs.sh OUT_DIR   then   diff -r OLD_DIR NEW_DIR
# (the synthetic sequences are made once under $HOMVIEW_RECORD_DATA, default /tmp/homview-record-data).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: record_outputs.sh OUT_DIR}
data=${HOMVIEW_RECORD_DATA:-/tmp/homview-record-data}
cargo build --release --bin homview --example online_dump
bin=target/release/homview
dump=target/release/examples/online_dump
mkdir -p "$out" "$data"
seqs=()
for spec in jerky:3 pan:4 orbit:5 climb:6; do
  p=${spec%%:*}; s=${spec##*:}
  [ -d "$data/$p-s$s" ] || $bin synth --preset "$p" --seed "$s" --frames 80 --size 960x540 --out "$data" >/dev/null
  seqs+=("$data/$p-s$s")
done
# The clean-start check: removed so a stale file can never pass as a new one.
rm -rf "${out:?}"/*
$bin --backend cpu track "${seqs[@]}" --out-dir "$out/track-cpu" >/dev/null
$bin --backend cpu track "${seqs[@]:0:2}" --out-dir "$out/track-cpu-h5-nofhe" --h 5 --no-fhe >/dev/null
$bin --backend cpu track "${seqs[@]:0:2}" --out-dir "$out/track-cpu-novcil" --no-vcil --set velocity=true >/dev/null
$bin --backend cpu track "${seqs[@]:0:1}" --out-dir "$out/track-cpu-nohmf" --no-hmf --no-vcil >/dev/null
$bin --backend gpu track "${seqs[@]:0:2}" --out-dir "$out/track-gpu" >/dev/null
for q in "${seqs[@]:0:2}"; do
  n=$(basename "$q")
  $bin --backend cpu fhe "$q" --h 10 --out "$out/fhe-$n-offline.txt" >/dev/null
  $bin --backend cpu fhe "$q" --h 10 --mode online --out "$out/fhe-$n-online.txt" >/dev/null
  $dump "$q" "$out/online-cpu-$n.txt" cpu >/dev/null
done
$bin --backend gpu fhe "${seqs[0]}" --h 10 --out "$out/fhe-gpu-offline.txt" >/dev/null
$dump "${seqs[0]}" "$out/online-gpu.txt" gpu >/dev/null
$bin --backend cpu homography assets/graf1.png assets/graf3.png --json > "$out/homography-graf.json"
$bin eval --gt-root "$data" --res-dir "$out/track-cpu" --json "$out/eval.json" >/dev/null
echo "recorded $(find "$out" -type f | wc -l) files in $out"
