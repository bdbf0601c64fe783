"""homview.supervision.Tracker against homview.Tracker: the same ids on the same frames, in the
supervision types (needs the supervision package, which scripts/test.sh installs)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import homview

if os.environ.get("CI") == "true":
    import supervision as sv  # in CI a missing package fails loudly
else:
    sv = pytest.importorskip("supervision")

from homview.supervision import Tracker as SvTracker  # noqa: E402
from test_homview import sequence  # noqa: E402,F401  (the fixture)

REPO = Path(__file__).resolve().parents[2]


def frames_of(seq, n):
    dets = np.loadtxt(seq / "det" / "det.txt", delimiter=",")
    for f in range(1, n + 1):
        d = dets[dets[:, 0] == f]
        yield f, d, homview.load_image(seq / "img1" / f"{f:06d}.jpg", bgr=True)


def test_the_adapter_gives_homview_trackers_ids(sequence):  # noqa: F811
    _, seq = sequence
    plain = homview.Tracker(480, 270, backend="cpu")
    adapter = SvTracker(480, 270, backend="cpu", include_coasting=True)
    matched_rows = coasting_rows = 0
    for f, d, frame in frames_of(seq, 40):
        xyxy = np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5]])
        expected = plain.update(np.column_stack([xyxy, d[:, 6], d[:, 7]]), frame)
        got = adapter.update(
            sv.Detections(xyxy=xyxy, confidence=d[:, 6], class_id=d[:, 7].astype(int)), frame
        )
        assert isinstance(got, sv.Detections)
        want = {(int(r[4]), int(r[7])) for r in expected if r[7] >= 0}
        coasting = got.data["coasting"]
        # Matched detections: the input's own boxes, with HomView's id for that detection.
        have = set()
        for box, tid, c in zip(got.xyxy, got.tracker_id, coasting):
            if c:
                continue
            k = int(np.flatnonzero((xyxy == box).all(axis=1))[0])
            have.add((int(tid), k))
        assert have == want, f
        want_coast = sorted(int(r[4]) for r in expected if r[7] < 0)
        assert sorted(got.tracker_id[coasting].tolist()) == want_coast, f
        assert np.all(got.confidence[coasting] == 0)
        matched_rows += len(want)
        coasting_rows += len(want_coast)
    assert matched_rows > 300 and coasting_rows > 0
    # Without coasting only matched detections come back; reset starts ids again.
    adapter = SvTracker(480, 270, backend="cpu", lost_track_buffer=30, track_activation_threshold=0.6)
    for f, d, frame in frames_of(seq, 3):
        xyxy = np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5]])
        got = adapter.update(sv.Detections(xyxy=xyxy, confidence=d[:, 6], class_id=d[:, 7].astype(int)), frame)
    assert len(got) > 0 and "coasting" not in got.data and got.tracker_id.min() >= 1
    adapter.reset()
    f, d, frame = next(frames_of(seq, 1))
    xyxy = np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5]])
    first = adapter.update(sv.Detections(xyxy=xyxy, confidence=d[:, 6], class_id=d[:, 7].astype(int)), frame)
    assert sorted(first.tracker_id.tolist())[:1] == [1]


def test_the_annotation_example_writes_a_video(sequence, tmp_path):  # noqa: F811
    _, seq = sequence
    out = tmp_path / "annotated.mp4"
    r = subprocess.run(
        [sys.executable, str(REPO / "python" / "examples" / "supervision_annotate.py"), str(seq), str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000
