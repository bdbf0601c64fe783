"""homview.VideoSource on a real stream over the loopback interface (ffmpeg sends a clip at its
frame rate over TCP to 127.0.0.1), and homview.Engine shared by trackers on two threads."""

import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

import homview
from test_homview import cli


def clip(root, seed, frames):
    cli("synth", "--preset", "pan", "--seed", seed, "--frames", frames, "--size", "320x180", "--out", root)
    seq = root / f"pan-s{seed}"
    mp4 = root / f"pan{seed}.mp4"
    subprocess.run(
        ["ffmpeg", "-v", "error", "-y", "-framerate", "30", "-i", str(seq / "img1" / "%06d.jpg"),
         "-c:v", "libx264", "-preset", "ultrafast", "-g", "10", "-pix_fmt", "yuv420p", str(mp4)],
        check=True,
    )
    return seq, mp4


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_video_source_yields_a_tcp_stream_frame_by_frame_as_bgr():
    root = Path(tempfile.mkdtemp(prefix="homview-py-live-"))
    seq, mp4 = clip(root, 41, 45)
    port = free_port()
    source = homview.VideoSource(f"tcp://127.0.0.1:{port}?listen", reconnect=0.5)
    result = {}

    def send():
        # The listener may not be up yet: retry a refused connection for a few seconds.
        for _ in range(50):
            r = subprocess.run(
                ["ffmpeg", "-v", "error", "-re", "-i", str(mp4), "-c", "copy", "-f", "mpegts",
                 f"tcp://127.0.0.1:{port}"],
                capture_output=True,
            )
            result["code"] = r.returncode
            if r.returncode == 0:
                return
            time.sleep(0.1)

    sender = threading.Thread(target=send)
    sender.start()
    frames = []
    with source:
        for number, t, frame in source:
            frames.append((number, t, frame))
    sender.join()
    assert result["code"] == 0
    assert [n for n, _, _ in frames] == list(range(1, 46))
    times = [t for _, t, _ in frames]
    assert times[0] == 0.0 and times == sorted(times) and times[-1] > 0.5
    # The same pixels as the file decoded: BGR, as OpenCV gives them.
    by_file = list(homview.VideoSource(str(mp4)))
    assert len(by_file) == 45 and source.dropped == 0
    assert frames[10][2].shape == (180, 320, 3) and frames[10][2].dtype == np.uint8
    assert np.array_equal(frames[10][2], by_file[10][2])
    first = homview.load_image(seq / "img1" / "000001.jpg", bgr=True).astype(int)
    assert np.abs(by_file[0][2].astype(int) - first).mean() < 8  # H.264 at its default quality


def test_one_engine_serves_trackers_on_two_threads_with_their_own_results():
    root = Path(tempfile.mkdtemp(prefix="homview-py-engine-"))
    seqs = [clip(root, s, 30)[0] for s in (42, 43)]

    def run(seq, tracker):
        dets = np.loadtxt(seq / "det" / "det.txt", delimiter=",")
        out = []
        for f in range(1, 31):
            d = dets[dets[:, 0] == f]
            boxes = np.column_stack([d[:, 2], d[:, 3], d[:, 2] + d[:, 4], d[:, 3] + d[:, 5], d[:, 6], d[:, 7]])
            out.append(tracker.update(boxes, homview.load_image(seq / "img1" / f"{f:06d}.jpg", bgr=True)))
        return out

    alone = [run(s, homview.Tracker(320, 180, backend="cpu")) for s in seqs]
    engine = homview.Engine(backend="cpu")
    assert engine.backend == "cpu" and engine.device == "CPU twins"
    shared = [None, None]
    threads = [
        threading.Thread(target=lambda k=k: shared.__setitem__(k, run(seqs[k], homview.Tracker(320, 180, engine=engine))))
        for k in range(2)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(alone, shared):
        assert len(a) == len(b) == 30 and sum(len(x) for x in a) > 100
        for x, y in zip(a, b):
            assert np.array_equal(x, y)


def test_the_live_detector_example_tracks_a_stream_as_the_command_line_does_online():
    import sys
    root = Path(tempfile.mkdtemp(prefix="homview-py-livedet-"))
    seq, mp4 = clip(root, 43, 40)
    det = seq / "det" / "det.txt"
    example = Path(__file__).resolve().parents[1] / "examples" / "live_detector.py"
    r = subprocess.run([sys.executable, str(example), str(mp4), str(det), "cpu"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    got = [tuple(int(v) for v in l.split(",")[:2]) for l in r.stdout.splitlines()]
    cli("track", mp4, "--det", det, "--online", "--out-dir", root / "cli")
    want = [tuple(int(v) for v in l.split(",")[:2]) for l in (root / "cli" / "pan43.txt").read_text().splitlines()]
    # The same tracks in the same frames (the CLI sorts each frame's rows by id).
    assert len(got) > 100 and sorted(got) == sorted(want)
