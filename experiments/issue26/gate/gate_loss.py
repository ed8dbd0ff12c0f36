# which moving points does the gate (package, defaults) drop on a dump? by semantic class and range
import sys, numpy as np, collections
from types import SimpleNamespace
from staticmap.datasets import open_sequence
from mambamos.labels import MOS_MOVING, mos_classes
from mambamos.inference.visibility import VisibilityGate
seq = open_sequence(sys.argv[1]); d = np.load(sys.argv[2]); poses = np.asarray(seq.poses); n = len(seq)
scans = [SimpleNamespace(index=f, points=d[f"pts{f}"].astype(np.float64)) for f in range(n)]
gate = VisibilityGate(); lost = collections.Counter(); tot = collections.Counter()
for t in range(0, n, 2):
    fr = [max(t - i, 0) for i in range(8)]
    pred = d[f"pred{t}"]; cls = mos_classes(d[f"lab{t}"]); mov = cls == MOS_MOVING
    vet = gate.vetoed(pred, [scans[i] for i in fr], [poses[i] for i in fr])
    v = np.zeros(len(pred), bool); v[vet] = True
    sem = d[f"lab{t}"] & 0xFFFF; r = np.linalg.norm(scans[t].points[:, :2], axis=1)
    for m, c in ((pred & mov, tot), (v & mov, lost)):
        for k, rr in zip(sem[m], r[m]): c[(int(k), int(min(rr // 10, 4)) * 10)] += 1
for key, v in sorted(tot.items(), key=lambda kv: -kv[1])[:14]:
    print("sem, range", key, "TP", v, "vetoed", lost[key], f"{100*lost[key]/v:.0f}%")
