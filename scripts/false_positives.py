#!/usr/bin/env python3
"""Where a tracker's false positives come from, against a synthetic (or any labelled) set.

    python3 scripts/false_positives.py RES_DIR SET_DIR

RES_DIR holds MOTChallenge result files `<seq>.txt`; SET_DIR holds the sequence folders
`<seq>/gt/gt.txt` and `<seq>/det/det.txt`. In every frame the rows are matched to the truth
greedily by IoU (at least 0.5, the highest first). Each row is then counted as a true positive
or a false one, by whether a detection of that frame overlaps it at IoU 0.5 or more (`det`: a
row on a detection; `nodet`: a coasted or filled row, or one moved far off its detection), and a
false positive also by its track (`falsetrack`: most of the track's rows are false) and by how
near the truth it lies (`near`: IoU 0.3-0.5 with a true box; `far`: less). Prints the counts,
largest first. Standard library only; slow on large sets (pairs by brute force per frame).
"""
import collections
import glob
import os
import sys


def iou(a, b):
    ax2, ay2 = a[0] + a[2], a[1] + a[3]
    bx2, by2 = b[0] + b[2], b[1] + b[3]
    iw = min(ax2, bx2) - max(a[0], b[0])
    ih = min(ay2, by2) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0
    i = iw * ih
    return i / (a[2] * a[3] + b[2] * b[3] - i)


def load(path, gt=False):
    """Rows by frame: (id, [left, top, width, height]); ground truth rows marked 0 are left out."""
    by_frame = collections.defaultdict(list)
    for line in open(path):
        v = line.strip().split(",")
        if len(v) < 6 or (gt and float(v[6]) == 0):
            continue
        by_frame[int(v[0])].append((int(v[1]), [float(x) for x in v[2:6]]))
    return by_frame


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    res_dir, root = sys.argv[1], sys.argv[2]
    counts = collections.Counter()
    for res in sorted(glob.glob(os.path.join(res_dir, "*.txt"))):
        name = os.path.basename(res)[:-4]
        rows = load(res)
        truth = load(os.path.join(root, name, "gt", "gt.txt"), gt=True)
        dets = load(os.path.join(root, name, "det", "det.txt"))
        per_track = collections.defaultdict(lambda: [0, 0])  # true, false rows
        judged = []
        for frame, frame_rows in rows.items():
            g = truth.get(frame, [])
            pairs = sorted(
                ((iou(r[1], q[1]), i, j) for i, r in enumerate(frame_rows) for j, q in enumerate(g)),
                reverse=True,
            )
            used_rows, used_truth = set(), set()
            for u, i, j in pairs:
                if u < 0.5:
                    break
                if i in used_rows or j in used_truth:
                    continue
                used_rows.add(i)
                used_truth.add(j)
            for i, (tid, box) in enumerate(frame_rows):
                tp = i in used_rows
                per_track[tid][0 if tp else 1] += 1
                near_truth = max((iou(box, q[1]) for q in g), default=0.0)
                on_det = max((iou(box, d[1]) for d in dets.get(frame, [])), default=0.0) >= 0.5
                judged.append((tid, tp, near_truth, on_det))
        for tid, tp, near_truth, on_det in judged:
            src = "det" if on_det else "nodet"
            if tp:
                counts[("TP", src)] += 1
                continue
            true_rows, false_rows = per_track[tid]
            kind = "falsetrack" if true_rows < false_rows else "truetrack"
            counts[(kind, "near" if near_truth >= 0.3 else "far", src)] += 1
    for key, n in counts.most_common():
        print(" ".join(key), n)


if __name__ == "__main__":
    main()
