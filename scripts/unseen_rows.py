#!/usr/bin/env python3
"""How a tracker's rows without a detection fare against the truth.

    python3 scripts/unseen_rows.py RES_DIR SET_DIR

RES_DIR holds MOTChallenge result files `<seq>.txt`; SET_DIR the sequence folders
`<seq>/gt/gt.txt` and `<seq>/det/det.txt`. A row is "unseen" when no detection of its frame
overlaps it at IoU 0.5 (a coasted box, a filled gap). Each unseen row is counted by where it lies
in its track (`head` before the track's first detected row, `interior` between two, `tail` after
the last), by whether a row of another track overlaps it at IoU 0.5 (`overlap`, two reports of
one place, or `alone`) and as a true positive or a false one (rows matched to the truth greedily
per frame by IoU, at least 0.5, the highest first: not CLEAR's identity-keeping matching, so an
overlapping pair's true row may be either). Standard library only; slow on large sets.
"""
import collections
import glob
import os
import sys

# The same IoU and file reading as the false-positive breakdown beside it.
from false_positives import iou, load


def count(res_dir, set_dir):
    c = collections.Counter()
    for path in sorted(glob.glob(os.path.join(res_dir, '*.txt'))):
        seq = os.path.basename(path)[:-4]
        res = load(path)
        gt = load(os.path.join(set_dir, seq, 'gt', 'gt.txt'), gt=True)
        det = load(os.path.join(set_dir, seq, 'det', 'det.txt'))
        on_det, true = {}, {}
        for fr, rows in res.items():
            truth = [b for _, b in gt.get(fr, [])]
            pairs = sorted(((iou(b, g), k, j) for k, (_, b) in enumerate(rows)
                            for j, g in enumerate(truth)), reverse=True)
            hit, used = set(), set()
            for v, k, j in pairs:
                if v < 0.5:
                    break
                if k not in hit and j not in used:
                    hit.add(k)
                    used.add(j)
            for k, (i, b) in enumerate(rows):
                on_det[(fr, i)] = any(iou(b, d) >= 0.5 for _, d in det.get(fr, []))
                true[(fr, i)] = k in hit
        frames = collections.defaultdict(list)
        for fr, rows in res.items():
            for i, _ in rows:
                frames[i].append(fr)
        for i, fs in frames.items():
            fs.sort()
            seen = [f for f in fs if on_det[(f, i)]]
            if not seen:
                continue
            for f in fs:
                if on_det[(f, i)]:
                    continue
                where = 'head' if f < seen[0] else 'tail' if f > seen[-1] else 'interior'
                b = next(bb for ii, bb in res[f] if ii == i)
                other = any(ii != i and iou(b, bb) >= 0.5 for ii, bb in res[f])
                c[(where, 'overlap' if other else 'alone', 'TP' if true[(f, i)] else 'FP')] += 1
    return c


if __name__ == '__main__':
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    for key, n in sorted(count(sys.argv[1], sys.argv[2]).items()):
        print(*key, n)
