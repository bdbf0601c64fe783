#!/usr/bin/env python3
"""OpenCV baseline for `cargo bench --bench homography`: ORB (2000 features) + brute-force
Hamming matching (cross-checked) + findHomography (RANSAC, 3 px) on the same frame pairs.
Usage (in a venv with opencv-python-headless):
    HOMVIEW_BENCH_DUMP=/tmp/hebench cargo bench --bench homography
    python scripts/opencv_orb_bench.py /tmp/hebench
"""
import sys, time
import cv2
import numpy as np

root = sys.argv[1]
print("opencv", cv2.__version__, "threads", cv2.getNumThreads())
for size in ["1280x720", "1920x1080"]:
    a = cv2.imread(f"{root}/{size}_a.png")
    b = cv2.imread(f"{root}/{size}_b.png")
    orb = cv2.ORB_create(nfeatures=2000)
    bf = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
    times = []
    for i in range(12):
        t = time.perf_counter()
        ga = cv2.cvtColor(a, cv2.COLOR_BGR2GRAY)
        gb = cv2.cvtColor(b, cv2.COLOR_BGR2GRAY)
        ka, da = orb.detectAndCompute(ga, None)
        kb, db = orb.detectAndCompute(gb, None)
        m = bf.match(da, db)
        src = np.float32([ka[x.queryIdx].pt for x in m])
        dst = np.float32([kb[x.trainIdx].pt for x in m])
        H, mask = cv2.findHomography(src, dst, cv2.RANSAC, 3.0)
        if i >= 2:
            times.append((time.perf_counter() - t) * 1e3)
    times.sort()
    print(f"{size}: OpenCV ORB+BF+findHomography median {times[len(times)//2]:.1f} ms, inliers {int(mask.sum())}")
