import sys

import numpy as np
from scipy.spatial import cKDTree

from mambamos.data import scans_to_current_frame, window_frames
from mambamos.frontend import window_poses
from staticmap.datasets import open_sequence
from mambamos.labels import MOS_MOVING, mos_classes

seq = open_sequence(sys.argv[1]); D = [np.load(d) for d in sys.argv[2:]]
poses = window_poses(seq, None, progress=False)
acc = {}
for f in range(1, len(seq)):
    fr = window_frames(f, 8)
    scans = [seq[i] for i in fr]
    pts = scans_to_current_frame(scans, [poses[i] for i in fr])
    old = pts[-1]; tree = cKDTree(old)
    cur = pts[0]; cls = mos_classes(scans[0].labels); mv = cls == MOS_MOVING
    if not mv.any(): continue
    d, _ = tree.query(cur[mv], k=1)
    r = np.linalg.norm(cur[mv], axis=1)
    for name, b in [("oldest-scan pt within 0.15m", d < 0.15), ("0.15-0.5m", (d >= 0.15) & (d < 0.5)), ("none within 0.5m", d >= 0.5)]:
        for rn, rb in [("<10m", r < 10), (">=10m", r >= 10)]:
            sel = b & rb
            a = acc.setdefault((name, rn), [0] + [0]*len(D))
            a[0] += int(sel.sum())
            for k, dd in enumerate(D): a[k+1] += int(dd[f"pred{f}"][mv][sel].sum())
tot = sum(v[0] for v in acc.values())
for k, v in acc.items(): print(k, v[0], f"{100*v[0]/tot:.1f}% of moving", "recall", [round(100*x/max(v[0],1),1) for x in v[1:]])
