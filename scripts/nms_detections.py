#!/usr/bin/env python3
"""Greedy non-maximum suppression of a labelled set's detections, into a new set.

    python3 scripts/nms_detections.py SRC_SET DST_SET [IOU]

For every sequence folder of SRC_SET, writes DST_SET/<seq>/det/det.txt with the detections of
each frame kept in score order unless a kept one overlaps them at IoU IOU (default 0.5) or
covers 80% of the smaller box (a part inside its whole); the sequence's other entries (img1/,
gt/, seqinfo.ini) are linked, not copied. A weak detector's set without its nested duplicates,
as a detector with NMS gives. Standard library only.
"""
import collections
import os
import sys


def overlap(a, b):
    """(IoU, share of the smaller box covered) of two (left, top, width, height) boxes."""
    iw = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    ih = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0, 0.0
    i = iw * ih
    return i / (a[2] * a[3] + b[2] * b[3] - i), i / min(a[2] * a[3], b[2] * b[3])


def main(src, dst, thr):
    for seq in sorted(os.listdir(src)):
        s, d = os.path.join(src, seq), os.path.join(dst, seq)
        if not os.path.isfile(os.path.join(s, 'det', 'det.txt')):
            continue
        os.makedirs(os.path.join(d, 'det'), exist_ok=True)
        for entry in os.listdir(s):
            if entry != 'det' and not os.path.lexists(os.path.join(d, entry)):
                os.symlink(os.path.abspath(os.path.join(s, entry)), os.path.join(d, entry))
        frames = collections.defaultdict(list)
        for line in open(os.path.join(s, 'det', 'det.txt')):
            f = line.strip().split(',')
            if len(f) >= 7:
                frames[int(f[0])].append((float(f[6]), [float(v) for v in f[2:6]], line))
        out = []
        for k in sorted(frames):
            kept = []
            for score, box, line in sorted(frames[k], key=lambda r: -r[0]):
                if all(max(overlap(box, b)[0] / thr, overlap(box, b)[1] / 0.8) < 1.0
                       for _, b, _ in kept):
                    kept.append((score, box, line))
            out += [line for _, _, line in kept]
        tmp = os.path.join(d, 'det', 'det.txt.part')
        with open(tmp, 'w') as f:
            f.writelines(out)
        os.replace(tmp, os.path.join(d, 'det', 'det.txt'))


if __name__ == '__main__':
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], float(sys.argv[3]) if len(sys.argv) == 4 else 0.5)
