"""Type stubs of the homview package."""

from os import PathLike
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "PathLike[str]"]

class Engine:
    """One compute device and its compiled kernels, shared by every ``Tracker(..., engine=e)``
    on any thread; engines of the same backend are the same device."""

    def __init__(self, backend: str = "auto") -> None: ...
    @property
    def backend(self) -> str: ...
    @property
    def device(self) -> str:
        """The adapter, or "CPU twins"."""

class VideoSource:
    """A live stream (rtsp://, udp://, tcp://, http(s)://, srt://, /dev/video0, "-" for
    standard input, or a file) read through ffmpeg; iterating yields ``(number, time, frame)``:
    the frame number from 1 in arrival order, seconds since the first frame, (H, W, 3) uint8
    BGR."""

    def __init__(
        self, url: str, *, reconnect: float = 5.0, max_lag: Optional[int] = None
    ) -> None: ...
    def __iter__(self) -> "VideoSource": ...
    def __next__(self) -> Tuple[int, float, npt.NDArray[np.uint8]]: ...
    @property
    def dropped(self) -> int:
        """Frames dropped because more than ``max_lag`` were waiting."""
    @property
    def frame_rate(self) -> Optional[float]:
        """The stream's frame rate as its decoder reports it (None until the first frame)."""
    def close(self) -> None: ...
    def __enter__(self) -> "VideoSource": ...
    def __exit__(self, *args: Any) -> None: ...

class Tracker:
    """The live tracker (online FHE, no look-ahead).

    ``update(dets, frame)`` takes an (N, 6) array ``x1, y1, x2, y2, score, class`` (or (N, 5)
    without the class column, class 0) and an
    (H, W, 3) uint8 frame (BGR unless ``rgb=True``) and returns an (M, 8) float64 array
    ``x1, y1, x2, y2, id, score, class, det_index`` (``det_index`` -1 and score 0 for a track
    reported while briefly undetected). A matched track's box is its filtered box (the motion
    model's, clipped to the image); ``det_index`` names the detection it matched, and
    ``raw_boxes=True`` reports the detections' boxes instead. ``frameless=True`` tracks from
    the boxes alone (no pixels: the camera motion from the boxes, no appearance), as
    ``homview track --det FILE --size WxH``; its ``update`` takes ``frame=None``.
    """

    def __init__(
        self,
        width: int,
        height: int,
        *,
        frame_rate: float = 30.0,
        backend: str = "auto",
        config: Union[None, Dict[str, Any], _Path] = None,
        latency: int = 0,
        engine: Optional["Engine"] = None,
        raw_boxes: bool = False,
        frameless: bool = False,
    ) -> None: ...
    def update(
        self,
        dets: npt.ArrayLike,
        frame: Optional[npt.NDArray[np.uint8]] = None,
        *,
        rgb: bool = False,
    ) -> npt.NDArray[np.float64]: ...
    def flush(self) -> List[npt.NDArray[np.float64]]:
        """With ``latency=N``: the frames still held back at the end, in frame order."""
    @property
    def latency(self) -> int:
        """Frames each frame's tracks are held back before ``update`` returns them."""
    @property
    def homography(self) -> npt.NDArray[np.float64]:
        """H(t-1 -> t) of the last frame, 3x3."""
    @property
    def frames(self) -> int:
        """Frames stepped so far."""

def track_sequence(
    path: _Path,
    out_dir: _Path,
    *,
    backend: str = "auto",
    det: Optional[_Path] = None,
    online: bool = False,
    force: bool = False,
    **settings: Any,
) -> Dict[str, Any]:
    """Tracks a sequence folder or video; writes ``out_dir/<seq>.txt`` (existing results are an
    error unless ``force=True``, as on the command line); returns a summary (``frames``,
    ``fps``, ``tracks``, ``fallbacks``, ``from_boxes``, and offline ``camera_path``: the frames
    whose camera motion from the boxes was ``refit`` and ``smoothed``, and ``every_frame``)."""

def evaluate(
    gt_root: _Path, res_dir: _Path, protocol: str = "default", seqs: Optional[List[str]] = None
) -> Dict[str, Any]:
    """The figures of ``homview eval --json``."""

def homography(
    img_a: npt.NDArray[np.uint8], img_b: npt.NDArray[np.uint8], *, backend: str = "auto"
) -> Tuple[npt.NDArray[np.float64], Dict[str, Any]]:
    """Key-frame homography mapping pixels of RGB image A to B, and ``ok``, ``inliers``,
    ``matches``, ``reason``."""

def load_image(path: _Path, *, bgr: bool = False) -> npt.NDArray[np.uint8]:
    """An image file as an (H, W, 3) uint8 array."""
