"""A real run with numpy alone: a `homview synth` sequence tracked frame by frame through
`Tracker.update`, then scored with `homview.evaluate`.

    homview synth --preset pan --seed 1 --frames 60 --size 960x540 --out /tmp/hv
    python python/examples/track_synthetic.py /tmp/hv/pan-s1
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import homview

seq = Path(sys.argv[1])
info = dict(l.split("=", 1) for l in (seq / "seqinfo.ini").read_text().split() if "=" in l)
w, h, n = int(info["imWidth"]), int(info["imHeight"]), int(info["seqLength"])
dets = np.loadtxt(seq / "det" / "det.txt", delimiter=",")
tracker = homview.Tracker(w, h)
lines = []
for f in range(1, n + 1):
    d = dets[dets[:, 0] == f]
    boxes = np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5], d[:, 6], d[:, 7]])
    frame = homview.load_image(seq / "img1" / f"{f:06d}.jpg", bgr=True)
    for x1, y1, x2, y2, tid, score, cls, _ in tracker.update(boxes, frame):
        lines.append(f"{f},{int(tid)},{x1:.2f},{y1:.2f},{x2 - x1:.2f},{y2 - y1:.2f},{score:.2f},-1,-1,-1")
res = Path(tempfile.mkdtemp())
(res / f"{seq.name}.txt").write_text("\n".join(lines) + "\n")
c = homview.evaluate(seq.parent, res, seqs=[seq.name])["sequences"][seq.name]
print(f"{seq.name}: HOTA {c['HOTA']:.3f} IDF1 {c['IDF1']:.3f} MOTA {c['MOTA']:.3f} IDSW {c['IDSW']}")
