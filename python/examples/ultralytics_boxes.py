"""Feeding ultralytics' detections into HomView.

With ultralytics installed, one frame's detections are `r = model(frame)[0]` and
`r.boxes.xyxy`, `r.boxes.conf`, `r.boxes.cls` (torch tensors; `.cpu().numpy()` gives arrays).
This example uses arrays recorded from such a `Results.boxes` so it runs without ultralytics:

    python python/examples/ultralytics_boxes.py
"""

import numpy as np

import homview

# As recorded from ultralytics' Results.boxes for one 640x384 frame (xyxy pixels, conf, cls).
xyxy = np.array([[12.5, 40.0, 60.25, 96.0], [300.0, 120.5, 352.0, 170.0], [500.0, 10.0, 540.0, 44.0]], np.float32)
conf = np.array([0.91, 0.77, 0.42], np.float32)
cls = np.array([2.0, 2.0, 0.0], np.float32)  # COCO classes: 2 car, 0 person


def to_homview(xyxy, conf, cls):
    """ultralytics boxes -> the (N, 6) array `Tracker.update` takes."""
    return np.column_stack([xyxy, conf, cls]).astype(np.float64)


tracker = homview.Tracker(640, 384, backend="cpu")
frame = np.full((384, 640, 3), 90, np.uint8)  # your BGR frame (as cv2 reads it)
for _ in range(3):
    tracks = tracker.update(to_homview(xyxy, conf, cls), frame)
print("x1 y1 x2 y2 id score class det_index")
print(np.round(tracks, 2))
assert tracks.shape[1] == 8 and len(tracks) >= 2
