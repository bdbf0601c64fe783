#!/usr/bin/env python3
"""BoT-SORT (roboflow `trackers`, sparse optical-flow camera motion compensation) over a
MOTChallenge sequence folder with its detections, as a yardstick for `homview track` on the
same machine and the same detections: the whole process, JPEG decoding (OpenCV) included.
`--tracker bytetrack` or `ocsort` runs `trackers`' ByteTrack or OC-SORT instead (no camera
compensation; the frames are still decoded, as a user's loop would).

    pip install trackers opencv-python-headless supervision
    python scripts/botsort_compare.py SEQ_DIR OUT.txt [--det DET.txt] [--tracker NAME]

Writes MOTChallenge rows (frame,id,left,top,width,height,score,-1,-1,-1) of confirmed tracks and
prints frames, seconds and fps. Time it beside homview with
`farm-bench --vs 'python scripts/botsort_compare.py SEQ /tmp/b.txt' -- homview track SEQ ...`.
"""
import argparse
import pathlib
import sys
import time

import cv2
import numpy as np
import supervision as sv
from trackers import BoTSORTTracker, ByteTrackTracker, OCSORTTracker

TRACKERS = {"botsort": BoTSORTTracker, "bytetrack": ByteTrackTracker, "ocsort": OCSORTTracker}


def read_detections(path):
    """Per-frame arrays (left, top, width, height, score) from a MOTChallenge det.txt."""
    by_frame = {}
    for line in pathlib.Path(path).read_text().splitlines():
        f = line.split(",")
        if len(f) < 7:
            continue
        by_frame.setdefault(int(float(f[0])), []).append([float(v) for v in f[2:7]])
    return {k: np.array(v, dtype=np.float32) for k, v in by_frame.items()}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("seq")
    p.add_argument("out")
    p.add_argument("--det")
    p.add_argument("--tracker", choices=sorted(TRACKERS), default="botsort")
    a = p.parse_args()
    seq = pathlib.Path(a.seq)
    dets = read_detections(a.det or seq / "det" / "det.txt")
    frames = sorted((seq / "img1").glob("*.jpg"))
    if not frames:
        sys.exit(f"{seq}/img1: no JPEG frames")
    tracker = TRACKERS[a.tracker](frame_rate=30.0)
    rows = []
    t0 = time.perf_counter()
    for i, path in enumerate(frames, start=1):
        image = cv2.imread(str(path))
        d = dets.get(i, np.zeros((0, 5), dtype=np.float32))
        xyxy = np.column_stack([d[:, 0], d[:, 1], d[:, 0] + d[:, 2], d[:, 1] + d[:, 3]])
        det = sv.Detections(xyxy=xyxy.reshape(-1, 4), confidence=d[:, 4])
        # Only BoT-SORT looks at the frame (its camera compensation); the others warn if given it.
        out = tracker.update(det, frame=image) if a.tracker == "botsort" else tracker.update(det)
        for box, tid, score in zip(out.xyxy, out.tracker_id, out.confidence):
            if tid is None or tid < 0:
                continue
            x0, y0, x1, y1 = (float(v) for v in box)
            rows.append(f"{i},{int(tid) + 1},{x0:.2f},{y0:.2f},{x1 - x0:.2f},{y1 - y0:.2f},{float(score):.4f},-1,-1,-1")
    secs = time.perf_counter() - t0
    pathlib.Path(a.out).write_text("\n".join(rows) + "\n")
    print(f"{len(frames)} frames in {secs:.2f} s ({len(frames) / secs:.1f} fps), {len(rows)} rows -> {a.out}")


if __name__ == "__main__":
    main()
