"""A live run with your own detector: frames from any stream (rtsp://, tcp://, a camera, a
file) through `homview.VideoSource`, your detector's boxes for each frame, `Tracker.update`,
and each frame's rows printed as MOTChallenge lines the moment the frame is tracked.

    python python/examples/live_detector.py URL DET.txt [BACKEND]

No model weights ship with HomView, so the "detector" here replays a MOTChallenge det.txt
(`homview synth` writes one): put your model's call in `detect`.
"""

import sys

import numpy as np

import homview

url, det_file = sys.argv[1], sys.argv[2]
backend = sys.argv[3] if len(sys.argv) > 3 else "auto"
table = np.loadtxt(det_file, delimiter=",", ndmin=2)


def detect(number, frame):
    """Your detector: an (N, 6) array x1, y1, x2, y2, score, class for this frame (BGR,
    H x W x 3 uint8). Replayed from the file here."""
    d = table[table[:, 0] == number]
    return np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5], d[:, 6], d[:, 7]])


tracker = None
with homview.VideoSource(url) as source:
    for number, t, frame in source:
        if tracker is None:
            # The settings given in seconds are taken at the stream's own rate.
            h, w = frame.shape[:2]
            tracker = homview.Tracker(w, h, frame_rate=source.frame_rate or 30.0, backend=backend)
        for x1, y1, x2, y2, tid, score, cls, _ in tracker.update(detect(number, frame), frame):
            print(f"{number},{int(tid)},{x1:.2f},{y1:.2f},{x2 - x1:.2f},{y2 - y1:.2f},{score:.2f},-1,-1,-1",
                  flush=True)
