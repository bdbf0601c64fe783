#!/usr/bin/env python3
"""Which objects identity switches happen on, by class and size: for each ground-truth object,
the track matched to it frame by frame (Hungarian on IoU >= 0.5), and each switch to a track
that was last matched to another object. A rough companion to `homview eval --explain` (which
follows TrackEval's matching exactly); needs numpy and scipy.
Usage: scripts/switch_classes.py GT_ROOT RES_DIR SEQ...
"""
import collections
import sys

import numpy as np
from scipy.optimize import linear_sum_assignment


def load(path):
    rows = collections.defaultdict(list)
    for line in open(path):
        v = line.strip().split(',')
        if len(v) >= 6:
            rows[int(float(v[0]))].append((int(float(v[1])), *map(float, v[2:6]), v[7] if len(v) > 7 else '-1'))
    return rows


def iou(a, b):
    iw = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


gt_root, res_dir, seqs = sys.argv[1], sys.argv[2], sys.argv[3:]
total = collections.Counter()
for seq in seqs:
    gt, res = load(f'{gt_root}/{seq}/gt/gt.txt'), load(f'{res_dir}/{seq}.txt')
    last, track_last = {}, {}
    for f in sorted(gt):
        g, r = gt[f], res.get(f, [])
        if not g or not r:
            continue
        m = np.array([[iou(a[1:5], b[1:5]) for b in r] for a in g])
        for i, j in zip(*linear_sum_assignment(-m)):
            if m[i, j] < 0.5:
                continue
            gid, tid = g[i][0], r[j][0]
            prev = track_last.get(tid)
            if gid in last and last[gid][1] != tid and prev is not None and prev[1] != gid:
                gap = 'after a gap' if f - last[gid][0] > 1 else 'continuous'
                cls = 'pedestrian' if g[i][5] == '1' else 'vehicle'
                size = '>= 40 px' if max(g[i][3], g[i][4]) >= 40 else '< 40 px'
                total[(gap, cls, size)] += 1
            last[gid] = (f, tid)
            track_last[tid] = (f, gid)
print('switches to a track last on another object:')
for k, v in sorted(total.items(), key=lambda x: -x[1]):
    print(f'{v:6d}  {k[0]:12s} {k[1]:10s} {k[2]}')
