"""Replacing a BoxMOT tracker with HomView: the same call, the same arrays.

BoxMOT:   tracker = BotSort(...); tracks = tracker.update(dets, img)
HomView:  tracker = homview.Tracker(w, h); tracks = tracker.update(dets, img)

`dets` is (N, 6) x1, y1, x2, y2, conf, cls; `img` the (H, W, 3) BGR frame; the result is
(M, 8) x1, y1, x2, y2, id, conf, cls, det_index — BoxMOT's layout (det_index -1 for a track
reported while briefly undetected). Runs without BoxMOT, on recorded arrays:

    python python/examples/replace_boxmot.py
"""

import numpy as np

import homview

h, w = 360, 640
img = np.zeros((h, w, 3), np.uint8)
img[::8, :, :] = 200  # some texture for the homography
tracker = homview.Tracker(w, h, backend="cpu")  # instead of BotSort(reid_weights=..., ...)
for t in range(5):
    dets = np.array([
        [100 + 3 * t, 100, 140 + 3 * t, 130, 0.9, 2],
        [300 - 2 * t, 200, 330 - 2 * t, 260, 0.8, 0],
    ])
    tracks = tracker.update(dets, img)
    ids = tracks[:, 4].astype(int).tolist()
    print(f"frame {t + 1}: ids {ids}, matched detections {tracks[:, 7].astype(int).tolist()}")
assert len(set(ids)) == 2
