"""The Python face of HomView against the command line: the same tracks as `homview track
--online`, the same figures as `homview eval --json`, bad arrays rejected, bounded memory."""

import json
import shutil
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

import homview

REPO = Path(__file__).resolve().parents[2]
BIN = os.environ.get("HOMVIEW_BIN", str(REPO / "target" / "release" / "homview"))


def cli(*args):
    r = subprocess.run([BIN, "--backend", "cpu", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def sequence():
    root = Path(tempfile.mkdtemp(prefix="homview-py-"))
    cli("synth", "--preset", "turn", "--seed", "21", "--frames", "40", "--size", "480x270", "--out", root)
    return root, root / "turn-s21"


def read_mot(path):
    rows = []
    for line in Path(path).read_text().splitlines():
        f, i, l, t, w, h = line.split(",")[:6]
        rows.append((int(f), int(i), float(l), float(t), float(w), float(h)))
    return sorted(rows)


def assert_same_rows(rows, expected):
    """The Python tracker's rows equal the command line's (boxes to the file's 2 decimals)."""
    rows = sorted(rows)
    assert len(rows) == len(expected) and len(rows) > 100
    for a, b in zip(rows, expected):
        assert a[:2] == b[:2], (a, b)
        assert all(abs(x - y) <= 0.011 for x, y in zip(a[2:], b[2:])), (a, b)


def test_tracker_gives_the_online_command_lines_tracks(sequence):
    root, seq = sequence
    dets = np.loadtxt(seq / "det" / "det.txt", delimiter=",")
    tracker = homview.Tracker(480, 270, backend="cpu")
    rows = []
    for f in range(1, 41):
        d = dets[dets[:, 0] == f]
        boxes = np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5], d[:, 6], d[:, 7]])
        frame = homview.load_image(seq / "img1" / f"{f:06d}.jpg", bgr=True)  # as OpenCV reads it
        out = tracker.update(boxes, frame)
        assert out.shape[1] == 8 and out.dtype == np.float64
        for x1, y1, x2, y2, tid, score, cls, di in out:
            assert di == -1 or 0 <= di < len(boxes)
            rows.append((f, int(tid), round(x1, 2), round(y1, 2), round(x2 - x1, 2), round(y2 - y1, 2)))
    assert tracker.homography.shape == (3, 3)
    out_dir = root / "cli-online"
    cli("track", seq, "--online", "--out-dir", out_dir, "--force")
    assert_same_rows(rows, read_mot(out_dir / "turn-s21.txt"))


def test_latency_gives_the_command_lines_late_decisions(sequence):
    root, seq = sequence
    dets = np.loadtxt(seq / "det" / "det.txt", delimiter=",")
    tracker = homview.Tracker(480, 270, backend="cpu", latency=5)
    assert tracker.latency == 5
    rows = []

    def add(frame_no, out):
        for x1, y1, x2, y2, tid, score, cls, di in out:
            assert di == -1
            rows.append((frame_no, int(tid), round(x1, 2), round(y1, 2), round(x2 - x1, 2), round(y2 - y1, 2)))

    for f in range(1, 41):
        d = dets[dets[:, 0] == f]
        boxes = np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5], d[:, 6], d[:, 7]])
        frame = homview.load_image(seq / "img1" / f"{f:06d}.jpg", bgr=True)
        out = tracker.update(boxes, frame)
        if f <= 5:
            assert out.shape == (0, 8), "nothing is decided in the first N calls"
        add(f - 5, out)
    rest = tracker.flush()
    assert len(rest) == 5
    for k, out in enumerate(rest):
        add(36 + k, out)
    out_dir = root / "cli-latency"
    cli("track", seq, "--online", "--latency", "5", "--out-dir", out_dir, "--force")
    assert_same_rows(rows, read_mot(out_dir / "turn-s21.txt"))


def test_a_frameless_tracker_gives_the_command_lines_tracks_from_detections_alone(sequence):
    root, seq = sequence
    dets = np.loadtxt(seq / "det" / "det.txt", delimiter=",")
    tracker = homview.Tracker(480, 270, backend="cpu", frameless=True)
    with pytest.raises(ValueError, match="frameless=True"):
        homview.Tracker(480, 270, backend="cpu").update(np.zeros((0, 6)), None)
    rows = []
    for f in range(1, 41):
        d = dets[dets[:, 0] == f]
        boxes = np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5], d[:, 6], d[:, 7]])
        for x1, y1, x2, y2, tid, score, cls, di in tracker.update(boxes):
            rows.append((f, int(tid), round(x1, 2), round(y1, 2), round(x2 - x1, 2), round(y2 - y1, 2)))
    out_dir = root / "cli-frameless"
    cli("track", "--det", seq / "det" / "det.txt", "--size", "480x270", "--online", "--out-dir", out_dir)
    assert_same_rows(rows, read_mot(out_dir / "turn-s21.txt"))


def test_evaluate_equals_eval_json(sequence):
    root, seq = sequence
    out_dir = root / "py-offline"
    summary = homview.track_sequence(seq, out_dir, backend="cpu")
    assert summary["frames"] == 40 and Path(summary["results"]).exists()
    report = homview.evaluate(root, out_dir, seqs=["turn-s21"])
    cli("eval", "--gt-root", root, "--res-dir", out_dir, "--seqs", "turn-s21", "--json", root / "eval.json")
    assert report == json.loads((root / "eval.json").read_text())
    assert 0.3 < report["combined"]["HOTA"] <= 1.0
    # Existing results are an error unless force=True, as on the command line.
    with pytest.raises(RuntimeError, match="results exist"):
        homview.track_sequence(seq, out_dir, backend="cpu")
    assert homview.track_sequence(seq, out_dir, backend="cpu", force=True)["frames"] == 40


def test_a_sequence_without_frames_has_its_camera_path_refit_offline(sequence):
    root, seq = sequence
    # The same sequence's detections and seqinfo.ini, its image folder left out.
    bare = root / "bare" / "turn-s21"
    (bare / "det").mkdir(parents=True)
    shutil.copy(seq / "det" / "det.txt", bare / "det" / "det.txt")
    shutil.copy(seq / "seqinfo.ini", bare / "seqinfo.ini")
    summary = homview.track_sequence(bare, root / "py-bare", backend="cpu")
    path = summary["camera_path"]
    assert summary["from_boxes"] > 0
    assert 0 < path["refit"] <= summary["frames"] and 0 < path["smoothed"] <= summary["frames"]
    assert path["every_frame"] is False
    online = homview.track_sequence(bare, root / "py-bare-online", backend="cpu", online=True)
    assert online["camera_path"] == {"every_frame": False, "refit": 0, "smoothed": 0}


def test_update_takes_detections_without_a_class_column():
    frame = np.zeros((48, 64, 3), np.uint8)
    five = np.array([[10, 10, 20, 22, 0.9]], dtype=np.float64)
    six = np.array([[10, 10, 20, 22, 0.9, 0]], dtype=np.float64)
    a = homview.Tracker(64, 48, backend="cpu", config={"track": {"hmf": False, "vcil": False}})
    b = homview.Tracker(64, 48, backend="cpu", config={"track": {"hmf": False, "vcil": False}})
    for _ in range(3):
        ra, rb = a.update(five, frame), b.update(six, frame)
        assert ra.shape == rb.shape and (ra == rb).all()
    assert ra.shape[0] == 1 and ra[0, 6] == 0
    with pytest.raises(ValueError):
        a.update(np.zeros((1, 4)), frame)


def test_bad_arrays_raise_value_errors():
    t = homview.Tracker(64, 48, backend="cpu")
    frame = np.zeros((48, 64, 3), np.uint8)
    good = np.array([[1, 1, 10, 10, 0.9, 1]], np.float64)
    t.update(good, frame)
    for dets, fr in [
        (np.zeros((1, 4)), frame),                         # wrong shape ((N, 5) is class 0)
        (np.array([[1, 1, np.nan, 10, 0.9, 1]]), frame),   # NaN
        (np.array([[5, 5, 1, 1, 0.9, 1]]), frame),         # x2 < x1
        (good, np.zeros((48, 63, 3), np.uint8)),           # wrong frame size
        (good, np.zeros((48, 64, 3), np.float32)),         # wrong dtype
        (np.array([["a"] * 6]), frame),                    # not numeric
    ]:
        with pytest.raises(ValueError):
            t.update(dets, fr)
    with pytest.raises(ValueError):
        homview.Tracker(64, 48, config={"track": {"high_score": 2.0}})
    assert t.frames == 1


def test_config_dict_and_homography():
    homview.Tracker(64, 48, backend="cpu", config={"track_buffer": 40, "fhe": {"h": 5}})
    a = homview.load_image(REPO / "assets" / "graf1.png")
    b = homview.load_image(REPO / "assets" / "graf3.png")
    h, info = homview.homography(a, b, backend="cpu")
    assert h.shape == (3, 3) and info["ok"] and info["inliers"] > 50


def rss_kib():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs /proc")
def test_three_hundred_frames_do_not_grow_memory():
    rng = np.random.default_rng(7)
    t = homview.Tracker(320, 240, backend="cpu")
    frame = rng.integers(0, 255, (240, 320, 3), dtype=np.uint8)
    base = None
    for f in range(300):
        xy = rng.uniform(0, 280, (60, 2))
        dets = np.column_stack([xy, xy + 20, rng.uniform(0.3, 1, 60), np.ones(60)])
        t.update(dets, frame)
        if f == 50:
            base = rss_kib()
    grown = rss_kib() - base
    assert grown < 20 * 1024, f"memory grew by {grown} KiB over 250 frames"
