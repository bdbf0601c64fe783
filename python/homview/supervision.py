"""HomView for Roboflow's ``supervision`` (and the ``trackers`` package's interface).

``homview.supervision.Tracker(width, height, ...)`` takes ``sv.Detections`` and the frame and
returns ``sv.Detections`` with ``tracker_id`` — the matched detections (in input order), and,
with ``include_coasting=True``, the tracks predicted through a brief miss (confidence 0,
``data["coasting"]`` True). Importable only when ``supervision`` is installed.

Argument names follow ``trackers`` (2.6) where they mean the same: ``lost_track_buffer``
(frames a lost track is kept, at 30 fps), ``frame_rate``, ``track_activation_threshold`` (the
score a detection needs to start a track), ``high_conf_det_threshold`` (the first stage's score),
``minimum_iou_threshold`` (the smallest similarity of a first-stage match). HomView has no
``minimum_consecutive_frames``: a track is reported once it is matched a second time.
"""

try:
    import supervision as sv
except ImportError as e:  # pragma: no cover - the message is the point
    raise ImportError(
        "homview.supervision needs the supervision package: pip install supervision"
    ) from e

import numpy as np

from . import Tracker as _Tracker

__all__ = ["Tracker"]


class Tracker:
    """The live HomView tracker with the ``supervision`` / ``trackers`` interface."""

    def __init__(
        self,
        width,
        height,
        *,
        lost_track_buffer=None,
        frame_rate=30.0,
        track_activation_threshold=None,
        high_conf_det_threshold=None,
        minimum_iou_threshold=None,
        include_coasting=False,
        backend="auto",
        engine=None,
        config=None,
    ):
        settings = dict(config or {})
        track = dict(settings.get("track", {}))
        if lost_track_buffer is not None:
            # trackers counts it at 30 fps; HomView scales seconds by the frame rate.
            track["lost_buffer_s"] = float(lost_track_buffer) / 30.0
        for key, value in (
            ("new_track_score", track_activation_threshold),
            ("high_score", high_conf_det_threshold),
            ("match_high", minimum_iou_threshold),
        ):
            if value is not None:
                track[key] = float(value)
        if track:
            settings["track"] = track
        self._args = dict(
            frame_rate=float(frame_rate),
            backend=backend,
            config=settings or None,
        )
        if engine is not None:
            self._args["engine"] = engine
        self._size = (int(width), int(height))
        self.include_coasting = bool(include_coasting)
        self._tracker = _Tracker(*self._size, **self._args)

    def reset(self):
        """Forgets every track (ids start again from 1), as ``trackers``' ``reset()``."""
        self._tracker = _Tracker(*self._size, **self._args)

    def update(self, detections, frame, *, rgb=False):
        """Tracks one frame: ``detections`` (``sv.Detections``, xyxy with optional confidence
        and class_id) and ``frame`` ((H, W, 3) uint8, BGR unless ``rgb=True``). Returns the
        matched detections with ``tracker_id`` (and the coasting tracks, if asked for)."""
        n = len(detections)
        conf = (
            np.ones(n) if detections.confidence is None else np.asarray(detections.confidence, float)
        )
        cls = (
            np.full(n, -1.0) if detections.class_id is None else np.asarray(detections.class_id, float)
        )
        dets = np.column_stack([np.asarray(detections.xyxy, float).reshape(n, 4), conf, cls])
        rows = self._tracker.update(dets, frame, rgb=rgb)
        matched = rows[rows[:, 7] >= 0]
        order = np.argsort(matched[:, 7], kind="stable")
        index = matched[order, 7].astype(int)
        out = detections[index]
        out.tracker_id = matched[order, 4].astype(int)
        if not self.include_coasting:
            return out
        out.data["coasting"] = np.zeros(len(out), bool)
        coast = rows[rows[:, 7] < 0]
        extra = sv.Detections(
            xyxy=coast[:, :4].copy(),
            confidence=np.zeros(len(coast)),
            class_id=coast[:, 6].astype(int),
            tracker_id=coast[:, 4].astype(int),
            data={"coasting": np.ones(len(coast), bool)},
        )
        return _merge(out, extra)


def _merge(a, b):
    """The rows of ``a`` then ``b``; fields missing on one side (a detector's extra data) are
    dropped rather than failing the merge."""
    if len(b) == 0:
        return a
    keys = set(a.data) & set(b.data)
    a.data = {k: a.data[k] for k in keys}
    b.data = {k: b.data[k] for k in keys}
    if a.confidence is None:
        a.confidence = np.ones(len(a))
    if a.class_id is None:
        a.class_id = np.full(len(a), -1)
    if a.mask is not None:
        a.mask = None
    return sv.Detections.merge([a, b])
