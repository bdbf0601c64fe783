"""Issue 19's Python items, as a user meets them: any array layout, a failed update that
changes nothing, a tracker used from other threads, and inputs validated as the CLI does."""

import os
import subprocess
import tempfile
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest

import homview

REPO = Path(__file__).resolve().parents[2]
BIN = os.environ.get("HOMVIEW_BIN", str(REPO / "target" / "release" / "homview"))


@pytest.fixture(scope="module")
def pan():
    root = Path(tempfile.mkdtemp(prefix="homview-py-field-"))
    r = subprocess.run(
        [BIN, "--backend", "cpu", "synth", "--preset", "jerky", "--seed", "22", "--frames", "24",
         "--size", "320x180", "--out", str(root)],
        capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    seq = root / "jerky-s22"
    dets = np.loadtxt(seq / "det" / "det.txt", delimiter=",")
    frames = [homview.load_image(seq / "img1" / f"{f:06d}.jpg", bgr=True) for f in range(1, 25)]
    boxes = []
    for f in range(1, 25):
        d = dets[dets[:, 0] == f]
        boxes.append(np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5], d[:, 6], d[:, 7]]))
    return frames, boxes


def run(tracker, frames, boxes, layout=lambda f: f):
    out, hs = [], []
    for f, b in zip(frames, boxes):
        out.append(tracker.update(b, layout(f)))
        hs.append(tracker.homography)
    return out, hs


# Item 1: a Fortran-ordered (or otherwise strided) frame is read by its indices, not its bytes.
def test_item01_any_frame_layout_gives_the_same_tracks(pan):
    frames, boxes = pan
    ref, ref_h = run(homview.Tracker(320, 180, backend="cpu"), frames, boxes)
    for layout in (np.asfortranarray, lambda f: np.ascontiguousarray(f[:, :, ::-1])[:, :, ::-1]):
        assert not layout(frames[0]).flags["C_CONTIGUOUS"]
        got, got_h = run(homview.Tracker(320, 180, backend="cpu"), frames, boxes, layout)
        for a, b in zip(ref, got):
            np.testing.assert_array_equal(a, b)
        for a, b in zip(ref_h, got_h):
            np.testing.assert_array_equal(a, b)


# Item 17: an update that fails (here: a crowd over the assignment's limit) changes nothing:
# giving the frame again afterwards gives the tracks of a run that never saw the failure.
def test_item17_a_failed_update_changes_nothing(pan):
    frames, boxes = pan
    # 6,000 overlapping boxes: in frame 3 they start 6,000 tentative tracks; given again in
    # frame 4 every track overlaps every box, 36 million candidate pairs, past the memory bound
    # on a frame's pairs (the assignment itself has no size limit).
    n = 6000
    rng = np.random.default_rng(5)
    crowd = np.column_stack([
        100 + rng.uniform(0, 2, n), 60 + rng.uniform(0, 2, n),
        130 + rng.uniform(0, 2, n), 90 + rng.uniform(0, 2, n),
        np.full(n, 0.9), np.full(n, 4.0)])
    with_crowd = list(boxes)
    with_crowd[2] = np.vstack([boxes[2], crowd])
    # The crowd is 6,000 copies of one box: duplicates, which the default (measured) rule
    # would leave out; kept here so that the pairs overflow.
    keep = {"track": {"duplicates": "off"}}
    clean, clean_h = run(homview.Tracker(320, 180, backend="cpu", config=keep), frames[:12],
                         with_crowd[:12])
    t = homview.Tracker(320, 180, backend="cpu", config=keep)
    run(t, frames[:3], with_crowd[:3])
    h_before = t.homography.copy()
    with pytest.raises(ValueError, match="candidate pairs, more than"):
        t.update(np.vstack([boxes[3], crowd]), frames[3])
    assert t.frames == 3
    np.testing.assert_array_equal(t.homography, h_before)
    rest, rest_h = run(t, frames[3:12], with_crowd[3:12])
    assert t.frames == 12
    for a, b in zip(clean[3:], rest):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(clean_h[3:], rest_h):
        np.testing.assert_array_equal(a, b)


# Item 18: a tracker made on one thread is used and dropped on others, without a panic.
def test_item18_tracker_works_from_other_threads(pan):
    frames, boxes = pan
    ref, _ = run(homview.Tracker(320, 180, backend="cpu"), frames[:8], boxes[:8])
    box = {}
    errors = []

    def make():
        box["t"] = homview.Tracker(320, 180, backend="cpu")

    def use(lo, hi):
        try:
            box.setdefault("out", []).extend(run(box["t"], frames[lo:hi], boxes[lo:hi])[0])
        except BaseException as e:  # a PanicException is a BaseException
            errors.append(e)

    def drop():
        del box["t"]

    for target, args in ((make, ()), (use, (0, 4)), (use, (4, 8)), (drop, ())):
        th = threading.Thread(target=target, args=args)
        th.start()
        th.join()
    assert not errors, errors
    for a, b in zip(ref, box["out"]):
        np.testing.assert_array_equal(a, b)
    # Two threads at once: one waits for the other; neither fails.
    t = homview.Tracker(320, 180, backend="cpu")
    results = []

    def step(k):
        try:
            results.append(t.update(boxes[k], frames[k]).shape[1])
        except BaseException as e:
            errors.append(e)

    threads = [threading.Thread(target=step, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors and results == [8, 8, 8, 8] and t.frames == 4


# Item 19: scores above 1 are clamped with a warning, absurd classes and NaN settings raise.
def test_item19_scores_classes_and_settings_validated(pan):
    frames, boxes = pan
    t = homview.Tracker(320, 180, backend="cpu")
    b = boxes[0].copy()
    b[:, 4] = 1.5
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        out = t.update(b, frames[0])
    assert any("clamped" in str(x.message) for x in w), [str(x.message) for x in w]
    assert len(out) > 0 and (out[:, 5] <= 1.0).all()
    b = boxes[1].copy()
    b[0, 5] = 1e12
    with pytest.raises(ValueError, match="class"):
        t.update(b, frames[1])
    b[0, 5] = 2.5
    with pytest.raises(ValueError, match="class"):
        t.update(b, frames[1])
    with pytest.raises(ValueError, match="high_score"):
        homview.Tracker(320, 180, backend="cpu", config={"high_score": float("nan")})
    with pytest.raises(ValueError, match="high_score"):
        homview.Tracker(320, 180, backend="cpu", config={"track": {"high_score": float("inf")}})


# Issue 41, item 8: one rule for every input: an infinite score is refused as a file refuses
# it (it was clamped to 1), and a box beyond 1e6 px too.
def test_issue41_infinite_scores_and_far_boxes_are_refused(pan):
    frames, boxes = pan
    t = homview.Tracker(320, 180, backend="cpu")
    b = boxes[0].copy()
    b[0, 4] = float("inf")
    with pytest.raises(ValueError, match="finite score"):
        t.update(b, frames[0])
    b = boxes[0].copy()
    b[0, 0] = 5e6
    b[0, 2] = 5e6 + 10
    with pytest.raises(ValueError, match="1e6 px"):
        t.update(b, frames[0])
    # The tracker is unharmed: the frame steps with good boxes.
    assert len(t.update(boxes[0], frames[0])) >= 0 and t.frames == 1


# Issue 42: what the tracker measured of the detector is visible: duplicates are left out only
# when the detector makes them (this standard detector does not), or when asked.
def test_issue42_duplicate_decision_is_visible(pan):
    frames, boxes = pan
    auto = homview.Tracker(320, 180, backend="cpu")
    on = homview.Tracker(320, 180, backend="cpu", config={"track": {"duplicates": "on"}})
    for f, b in zip(frames, boxes):
        auto.update(b, f)
        on.update(b, f)
    assert auto.duplicates_left_out is None
    share = on.duplicates_left_out
    assert share is not None and 0.0 <= share < 0.05
    # Births beside matched boxes are held back only for a detector measured to make shifted
    # copies as well: not this one, even with duplicates on.
    assert auto.shifted_copies_held_back is None
    assert on.shifted_copies_held_back is None


# Issue 42, item 2: the birth threshold the tracker uses is visible: a clean detector keeps
# the settings' new_track_score; fixed births are the setting whatever the detector.
def test_issue42_birth_score_is_visible(pan):
    frames, boxes = pan
    auto = homview.Tracker(320, 180, backend="cpu")
    fixed = homview.Tracker(
        320, 180, backend="cpu", config={"track": {"birth": "fixed", "new_track_score": 0.7}}
    )
    for f, b in zip(frames, boxes):
        auto.update(b, f)
        fixed.update(b, f)
    assert auto.birth_score == pytest.approx(0.6)
    assert fixed.birth_score == pytest.approx(0.7)
