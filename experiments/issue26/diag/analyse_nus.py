import sys
from collections import defaultdict

import numpy as np
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from mambamos.labels import MOS_MOVING, mos_classes

seqp = sys.argv[1]; D = [np.load(d) for d in sys.argv[2:]]
poses = np.loadtxt(f"{seqp}/poses.txt").reshape(-1, 3, 4)
N = len([k for k in D[0].files if k.startswith("lab")])
CL = {32:"car",33:"bus",34:"truck",35:"constr",36:"trailer",37:"motorcyclist",38:"cyclist",39:"pedestrian"}
rows = []; fp = defaultdict(lambda: [0] + [0]*len(D))
for f in range(N):
    lab = D[0][f"lab{f}"]; pts = D[0][f"pts{f}"]; seg = np.fromfile(f"{seqp}/lidarseg/{f:06d}.lidarseg", np.uint8)
    cls = mos_classes(lab); mv = np.flatnonzero(cls == MOS_MOVING); r = np.linalg.norm(pts, axis=1)
    st = (cls != MOS_MOVING) & (cls != 0)
    for k, d in enumerate(D):
        p = d[f"pred{f}"]
        for c in np.unique(seg[st]):
            s = st & (seg == c); a = fp[("class", int(c))]; a[0] += int(s.sum()) if k == 0 else 0; a[k+1] += int((p & s).sum())
        for lo, hi in [(0,5),(5,10),(10,20),(20,50),(50,200)]:
            s = st & (r >= lo) & (r < hi); a = fp[("range", lo)]; a[0] += int(s.sum()) if k == 0 else 0; a[k+1] += int((p & s).sum())
        e = (seg == 31); a = fp[("ego returns (label 0)", 31)]; a[0] += int(e.sum()) if k == 0 else 0; a[k+1] += int((p & e).sum())
    if not len(mv): continue
    tree = cKDTree(pts[mv]); pairs = tree.query_pairs(0.7, output_type="ndarray")
    import scipy.sparse as sp
    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:,0], pairs[:,1])), shape=(len(mv), len(mv)))
    nc, comp = connected_components(g, directed=False)
    for c in range(nc):
        idx = mv[comp == c]
        rows.append(dict(f=f, kind=CL.get(int(np.bincount(seg[idx]).argmax()), "?"), range=float(np.median(r[idx])), n=len(idx),
                         tp=[int(d[f"pred{f}"][idx].sum()) for d in D]))
tot = sum(x["n"] for x in rows)
print("moving pts", tot, "recall", [round(100*sum(x["tp"][k] for x in rows)/tot,1) for k in range(len(D))])
def show(name, key, edges):
    print(f"\n== by {name}")
    groups = defaultdict(list)
    for x in rows:
        v = x[key]; g = v if edges is None else next((f"{lo}-{hi}" for lo, hi in zip(edges[:-1], edges[1:]) if lo <= v < hi), "?")
        groups[g].append(x)
    keys = sorted(groups) if edges is None else [f"{lo}-{hi}" for lo, hi in zip(edges[:-1], edges[1:])]
    for g in keys:
        rs = groups.get(g, []); n = sum(x["n"] for x in rs)
        if n: print(f"{g:>12} clusters {len(rs):4d} pts {n:6d} ({100*n/tot:4.1f}%) recall", " ".join(f"{100*sum(x['tp'][k] for x in rs)/n:5.1f}" for k in range(len(D))))
show("class", "kind", None); show("range m", "range", [0,5,10,20,30,40,50,100]); show("points per cluster", "n", [0,10,30,100,300,1000,100000])
show("frame", "f", [0,1,7,40])
print("\n== static flagged (share %), by lidarseg class and range; ego returns")
for key in sorted(fp, key=str):
    a = fp[key]
    if a[0] > 2000: print(key, a[0], [round(100*x/a[0],2) for x in a[1:]])
