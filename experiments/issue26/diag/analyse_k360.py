import json
import sys
from collections import defaultdict

import numpy as np

from staticmap.datasets import open_sequence
from staticmap.io.kitti import read_kitti_poses
from mambamos.labels import MOS_MOVING, mos_classes

path = sys.argv[1]; dumps = sys.argv[2:]
cfg = json.load(open(f"{path}/composite.json"))
bg = open_sequence(cfg.pop("background")); poses = read_kitti_poses(cfg.pop("poses")); cfg.pop("frames")
T = np.arange(len(bg)) * 0.1
class _S: pass
seq = bg
rows = []
KIND = {252:"car",258:"van",257:"bus",259:"trl/fence/gen",254:"person",253:"cyclist"}
def cent(g, i):
    lab = D[0][f"lab{g}"]; sel = (lab >> 16) == i
    if sel.sum() < 3: return None
    p = D[0][f"pts{g}"][sel]
    return (p @ poses[g][:3,:3].T + poses[g][:3,3]).mean(0)  # per (frame, instance): kind, speed, disp over window, range, npts, tp per dump
D = [np.load(d) for d in dumps]
for f in range(len(seq)):
    lab = D[0][f"lab{f}"]; pts = D[0][f"pts{f}"]
    cls = mos_classes(lab); inst = lab >> 16
    mov = cls == MOS_MOVING
    for i in np.unique(inst[mov]):
        sel = mov & (inst == i)
        kind = KIND.get(int(np.bincount((lab[sel] & 0xFFFF).astype(np.int64)).argmax()), "?")
        c = cent(f, i); c0 = None
        for g in range(f - 7, f):
            if g >= 0: c0 = cent(g, i)
            if c0 is not None: break
        disp = np.nan if c is None or c0 is None else float(np.hypot(*(c - c0)[:2])) * 7 / (f - g)
        speed = np.nan if c0 is None else disp / (T[f] - T[max(f-7,0)])
        rng = float(np.median(np.linalg.norm(pts[sel], axis=1)))
        rows.append(dict(f=f, inst=int(i), kind=kind, speed=speed, disp=disp,
                         range=rng, n=int(sel.sum()), tp=[int(d[f"pred{f}"][sel].sum()) for d in D]))
def show(name, key, edges):
    print(f"\n== by {name}")
    groups = defaultdict(list)
    for r in rows:
        v = r[key]
        g = v if edges is None else next((f"{lo}-{hi}" for lo, hi in zip(edges[:-1], edges[1:]) if lo <= v < hi), "?")
        groups[g].append(r)
    for g in (sorted(groups) if edges is None else [f"{lo}-{hi}" for lo, hi in zip(edges[:-1], edges[1:])]):
        rs = groups.get(g, [])
        n = sum(r["n"] for r in rs)
        if not n: continue
        rec = " ".join(f"{100*sum(r['tp'][k] for r in rs)/n:5.1f}" for k in range(len(D)))
        print(f"{g!s:>12} objs {len(rs):4d} pts {n:7d} ({100*n/tot:4.1f}%) recall {rec}")
tot = sum(r["n"] for r in rows)
print("dumps", dumps, "total moving pts", tot, "overall recall", [round(100*sum(r['tp'][k] for r in rows)/tot,1) for k in range(len(D))])
show("kind", "kind", None)
show("range m", "range", [0, 10, 20, 30, 40, 45, 50, 55, 60, 80, 200])
show("speed m/s (centroid)", "speed", [0, 0.5, 1, 2, 4, 8, 30])
show("centroid displacement over the 8-scan window (m)", "disp", [0, 0.25, 0.5, 1, 2, 4, 100])
show("points per object in the scan", "n", [0, 10, 30, 100, 300, 1000, 100000])
show("frame (window clamped at start <7)", "f", [0, 1, 7, 15, 30])
# objects beyond 50 m: share of their pts
# FP analysis: static pts flagged by range
print("\n== static flagged by range (labelled static only)")
for k, d in enumerate(D):
    out = []
    for lo, hi in [(0, 10), (10, 20), (20, 50), (50, 200)]:
        a = b = 0
        for f in range(len(seq)):
            lab = d[f"lab{f}"]; cls = mos_classes(lab); r = np.linalg.norm(d[f"pts{f}"], axis=1)
            st = (cls != MOS_MOVING) & (cls != 0) & (r >= lo) & (r < hi)
            a += int((d[f"pred{f}"] & st).sum()); b += int(st.sum())
        out.append(f"{lo}-{hi}: {100*a/max(b,1):.2f}% of {b}")
    print(dumps[k], "; ".join(out))
