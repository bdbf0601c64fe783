"""A clip through homview.supervision.Tracker, drawn with supervision's annotators.

    python python/examples/supervision_annotate.py SEQ_DIR OUT.mp4

SEQ_DIR is a sequence folder (img1/*.jpg and det/det.txt, e.g. from `homview synth`); the
detections stand in for your detector's `sv.Detections`. Writes OUT.mp4 with boxes, labels
("#id class") and the traces of the last 30 frames.
"""

import sys
from pathlib import Path

import numpy as np
import supervision as sv

import homview
from homview.supervision import Tracker


def main(seq, out):
    seq = Path(seq)
    frames = sorted((seq / "img1").glob("*.jpg"))
    first = homview.load_image(frames[0], bgr=True)
    h, w = first.shape[:2]
    dets = np.loadtxt(seq / "det" / "det.txt", delimiter=",", ndmin=2)
    tracker = Tracker(w, h, include_coasting=True)
    boxes, labels, traces = sv.BoxAnnotator(), sv.LabelAnnotator(), sv.TraceAnnotator(trace_length=30)
    with sv.VideoSink(str(out), video_info=sv.VideoInfo(width=w, height=h, fps=30)) as sink:
        for f, path in enumerate(frames, start=1):
            frame = homview.load_image(path, bgr=True)
            d = dets[dets[:, 0] == f]
            detections = sv.Detections(
                xyxy=np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5]]),
                confidence=d[:, 6],
                class_id=d[:, 7].astype(int),
            )
            tracked = tracker.update(detections, frame)
            names = [f"#{t} {c}" for t, c in zip(tracked.tracker_id, tracked.class_id)]
            frame = boxes.annotate(frame.copy(), tracked)
            frame = labels.annotate(frame, tracked, labels=names)
            frame = traces.annotate(frame, tracked)
            sink.write_frame(frame)
    print(f"wrote {out}: {len(frames)} frames")


if __name__ == "__main__":
    main(*sys.argv[1:3])
