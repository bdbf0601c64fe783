#!/usr/bin/env python3
"""Per-frame error of homographies against the exact ones of a synthetic sequence.

    scripts/homography_error.py ESTIMATED.txt SEQ/homography.txt WIDTH HEIGHT

Both files in homography.txt format (`homview fhe SEQ --out ESTIMATED.txt` writes one). For
every frame after the first: the mean distance (px) between the two H(t-1 -> t) on a 20x16 grid
of the frame, as examples/fhe_table.rs measures it. Prints the mean, 95th percentile and largest
over frames.
"""
import math
import sys


def load(path):
    out = {}
    for line in open(path):
        v = [float(x) for x in line.strip().split(",")]
        out[int(v[0])] = v[1:]
    return out


def apply(h, x, y):
    w = h[6] * x + h[7] * y + h[8]
    return ((h[0] * x + h[1] * y + h[2]) / w, (h[3] * x + h[4] * y + h[5]) / w)


def main():
    est, truth = load(sys.argv[1]), load(sys.argv[2])
    width, height = float(sys.argv[3]), float(sys.argv[4])
    grid = [((i + 0.5) * width / 20, (j + 0.5) * height / 16) for i in range(20) for j in range(16)]
    errors = []
    for f in sorted(est):
        if f == 1 or f not in truth:
            continue
        d = 0.0
        for x, y in grid:
            p, q = apply(est[f], x, y), apply(truth[f], x, y)
            d += min(math.hypot(p[0] - q[0], p[1] - q[1]), 1e3)
        errors.append(d / len(grid))
    errors.sort()
    # The 95th percentile with linear interpolation between ranks (numpy's default).
    k = 0.95 * (len(errors) - 1)
    lo = int(math.floor(k))
    hi = min(lo + 1, len(errors) - 1)
    p95 = errors[lo] + (errors[hi] - errors[lo]) * (k - lo)
    print(f"mean {sum(errors) / len(errors):.3f} p95 {p95:.3f} max {errors[-1]:.2f}")


if __name__ == "__main__":
    main()
