"""HomView: multi-object tracking for video from moving cameras (drones first).

The engine is Rust (``homview`` crate); this package is its Python face:

- :class:`Tracker` — the live tracker, ``update(dets, frame)`` per frame with BoxMOT's array
  conventions;
- :func:`track_sequence` — a whole sequence folder or video, as ``homview track``;
- :func:`evaluate` — HOTA, CLEAR and Identity metrics, the same numbers as ``homview eval --json``;
- :func:`homography` — the key-frame homography between two images;
- :func:`load_image` — an image file as an (H, W, 3) uint8 array (no OpenCV or Pillow needed);
- :class:`Engine` — one device and its kernels shared by many trackers (``Tracker(..., engine=e)``);
- :class:`VideoSource` — a live stream (RTSP, UDP, TCP, HTTP, SRT, a V4L2 device, standard input)
  read through ffmpeg, yielding ``(number, time, frame)``.
"""

import json as _json

from ._homview import Engine, Tracker, VideoSource, track_sequence, homography, load_image
from ._homview import evaluate_json as _evaluate_json

__all__ = [
    "Engine",
    "Tracker",
    "VideoSource",
    "track_sequence",
    "evaluate",
    "homography",
    "load_image",
]


def evaluate(gt_root, res_dir, protocol="default", seqs=None):
    """Scores ``res_dir/<seq>.txt`` against ``gt_root`` (MOTChallenge, VisDrone-MOT or UAVDT
    layouts): ``{"sequences": {seq: {...}}, "combined": {...}}`` with HOTA, DetA, AssA, LocA,
    DetRe, DetPr, AssRe, AssPr, MOTA, MOTP, IDF1, IDP, IDR (fractions) and IDSW, FP, FN, MT, PT,
    ML, Frag (counts) — exactly ``homview eval --json``. ``seqs``: the sequence names to score
    (default: every sequence under ``gt_root``)."""
    names = None if seqs is None else [str(s) for s in seqs]
    return _json.loads(_evaluate_json(str(gt_root), str(res_dir), protocol, names))
