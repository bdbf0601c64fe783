"""The binding's overhead: per-frame time of `Tracker.update` against the Rust API's
`Tracker::step` on the same frames and detections (both with frames decoded beforehand).

    python python/examples/overhead.py SEQ_DIR   # a `homview synth` sequence
    cargo run --release --example step_timing -- SEQ_DIR
"""

import sys
import time
from pathlib import Path

import numpy as np

import homview

seq = Path(sys.argv[1])
info = dict(l.split("=", 1) for l in (seq / "seqinfo.ini").read_text().split() if "=" in l)
w, h, n = int(info["imWidth"]), int(info["imHeight"]), int(info["seqLength"])
dets = np.loadtxt(seq / "det" / "det.txt", delimiter=",")
frames = [homview.load_image(seq / "img1" / f"{f:06d}.jpg", bgr=True) for f in range(1, n + 1)]
per_frame = []
for f in range(1, n + 1):
    d = dets[dets[:, 0] == f]
    per_frame.append(np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5], d[:, 6], d[:, 7]]))
best = float("inf")
for _ in range(3):
    t = homview.Tracker(w, h, backend="cpu")
    t0 = time.perf_counter()
    for d, fr in zip(per_frame, frames):
        t.update(d, fr)
    best = min(best, (time.perf_counter() - t0) * 1e3 / n)
print(f"python Tracker.update: {best:.3f} ms/frame (best of 3), "
      f"{np.mean([len(d) for d in per_frame]):.0f} detections per frame")
