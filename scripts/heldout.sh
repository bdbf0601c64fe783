#!/usr/bin/env bash
# Accuracy on the synthetic sets, offline and online, with any extra `homview track` arguments:
#   scripts/heldout.sh SET LABEL [track args...]     (SET: dev or heldout)
# dev (seeds 21, 22) is for choosing settings; heldout (seeds 1001, 1002) is only reported.
# Each set: the six camera presets x two seeds x four scenes — standard, --hard-detector
# (occl), --traffic --hard-detector (traffic), --traffic --buildings --hard-detector (city:
# parallax, objects hidden behind buildings, stop-and-go queues, crossing groups), and two
# parallax scenes: low (slow and low over tall buildings: --buildings --tall --altitude 0.5
# --speed 0.5 --hard-detector) and fastbldg (fast over tall buildings: --traffic --buildings
# --tall --altitude 0.7 --speed 2 --hard-detector) and downtown (slow and low over a dense
# town centre: --buildings --tall --dense-buildings --altitude 0.6 --speed 0.5
# --hard-detector) — and two with detector noise that is not white (--det-bias 0.8: most of
# the jitter a per-object bias drifting slowly): stdbias (the standard scene) and citybias
# (the city scene) — and two with a weak detector as real ones are (--weak-detector: half the
# objects missed, loose boxes, duplicates, false boxes repeated on static clutter, scores of
# true and false boxes overlapping): weak (the standard scene) and cityweak (the city scene),
# and the same two with ranked scores (--weak-scores ranked: more boxes, its confident ones
# mostly true, a long tail of low-scored false ones, as SSDLite on tiles): weakr and cityweakr
# — and weak and weakr with errors that persist (--weak-persist 15: whether an object is found,
# its duplicates, looseness, jitter and score, a clutter place's firing drift over about 15
# frames instead of being drawn afresh, as a real detector repeats itself): weakp and weakrp
# — and weakp with shifted copies (--weak-shifted 0.5: half the found objects also get a box of
# their size moved a quarter to a half of it aside, a tile seam's or a sliding window's
# neighbour, near the object but not nested in it): weakps — and weakp at night (--ground night:
# a weak detector and a picture that says little to the camera stage together): weakpnight
# — objects that change their motion at random moments (--erratic: people milling about,
# stop-and-go; a constant velocity carried over a gap often misses), with the standard detector
# and with weakp's: erratic and weakpe — a street filmed by a walking camera (--preset walk, six
# streets per seed: people only, big near and small far, hiding each other), with the standard
# detector and with weakp's: street and streetweak — and with weakp's boxes 2.5 times as loose
# (--weak-loose 2.5: mean IoU of a hit about 0.63, as real detectors' loose boxes): streetloose — three where the image says little to the camera stage (the standard scene over snow, water
# and at night: --ground snow|water|night) and one without pixels (nopix: the standard scene's
# detections alone, its img1/ removed, tracked from the boxes)
# — 90 frames at 960x540, made once under
# $HOMVIEW_SETS (default /tmp/homview-sets). HOMVIEW_SCENES and HOMVIEW_MODES pick a subset
# (e.g. HOMVIEW_MODES=online for online-only arguments such as --latency 10). Prints one line per scene and mode: combined
# HOTA IDF1 MOTA IDSW LocA FP (TrackEval's rules over the 12 sequences).
set -euo pipefail
cd "$(dirname "$0")/.."
set_name=${1:?usage: heldout.sh dev|heldout LABEL [track args...]}
label=${2:?label}
shift 2
case $set_name in
  dev) seeds="21 22" ;;
  heldout) seeds="1001 1002" ;;
  *) echo "set must be dev or heldout" >&2; exit 2 ;;
esac
bin=${HOMVIEW_BIN:-target/release/homview}
root=${HOMVIEW_SETS:-/tmp/homview-sets}/$set_name
scenes=${HOMVIEW_SCENES:-std occl traffic city low fastbldg downtown stdbias citybias weak cityweak weakr cityweakr weakp weakrp weakps weakpnight erratic weakpe street streetweak streetloose snow water night nopix}
for scene in $scenes; do
  case $scene in
    std) flags=() ;;
    occl) flags=(--hard-detector) ;;
    traffic) flags=(--traffic --hard-detector) ;;
    city) flags=(--traffic --buildings --hard-detector) ;;
    low) flags=(--buildings --tall --altitude 0.5 --speed 0.5 --hard-detector) ;;
    downtown) flags=(--buildings --tall --dense-buildings --altitude 0.6 --speed 0.5 --hard-detector) ;;
    fastbldg) flags=(--traffic --buildings --tall --altitude 0.7 --speed 2 --hard-detector) ;;
    stdbias) flags=(--det-bias 0.8) ;;
    citybias) flags=(--traffic --buildings --hard-detector --det-bias 0.8) ;;
    weak) flags=(--weak-detector) ;;
    cityweak) flags=(--traffic --buildings --weak-detector) ;;
    weakr) flags=(--weak-detector --weak-scores ranked) ;;
    cityweakr) flags=(--traffic --buildings --weak-detector --weak-scores ranked) ;;
    weakp) flags=(--weak-detector --weak-persist 15) ;;
    weakrp) flags=(--weak-detector --weak-scores ranked --weak-persist 15) ;;
    weakps) flags=(--weak-detector --weak-persist 15 --weak-shifted 0.5) ;;
    weakpnight) flags=(--weak-detector --weak-persist 15 --ground night) ;;
    street) flags=() ;;
    streetweak) flags=(--weak-detector --weak-persist 15) ;;
    streetloose) flags=(--weak-detector --weak-persist 15 --weak-loose 2.5) ;;
    erratic) flags=(--erratic) ;;
    weakpe) flags=(--weak-detector --weak-persist 15 --erratic) ;;
    snow|water|night) flags=(--ground "$scene") ;;
    nopix) flags=() ;;
    *) echo "unknown scene $scene" >&2; exit 2 ;;
  esac
  mkdir -p "$root/$scene"
  # The street scenes are all the walking camera's: six streets per seed (seed, seed + 100, ...).
  presets="hover turn climb pan orbit jerky"; scene_seeds=$seeds
  case $scene in street*)
    presets=walk; scene_seeds=$(for s in $seeds; do for k in 0 1 2 3 4 5; do echo $((s + 100 * k)); done; done) ;;
  esac
  for p in $presets; do
    for s in $scene_seeds; do
      n=$(ls -d "$root/$scene/$p-s$s"* 2>/dev/null | head -1 || true)
      [ -n "$n" ] || $bin synth --preset $p --seed $s --frames 90 --size 960x540 --out "$root/$scene" "${flags[@]}" >/dev/null
      [ "$scene" != nopix ] || rm -rf "$root/$scene/$p-s$s"/img1
    done
  done
done
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for scene in $scenes; do
  for mode in ${HOMVIEW_MODES:-offline online}; do
    m=(); [ $mode = online ] && m=(--online)
    $bin --backend cpu track "$root/$scene"/* --out-dir "$out/$scene-$mode" --force "${m[@]}" "$@" >/dev/null 2>&1
    line=$($bin eval --gt-root "$root/$scene" --res-dir "$out/$scene-$mode" | grep '^COMBINED')
    # COMBINED HOTA DetA AssA LocA MOTA MOTP IDF1 IDP IDSW FP FN ...
    echo "$set_name $label $scene $mode" $(echo "$line" | awk '{print "HOTA", $2, "IDF1", $8, "MOTA", $6, "IDSW", $10, "LocA", $5, "FP", $11}')
  done
done
