import sys, time, numpy as np
from types import SimpleNamespace
from staticmap.datasets import open_sequence
from mambamos.inference.visibility import VisibilityGate
seq = open_sequence(sys.argv[1]); d = np.load(sys.argv[2]); poses = np.asarray(seq.poses); n = len(seq)
scans = [SimpleNamespace(index=f, points=d[f"pts{f}"].astype(np.float64)) for f in range(n)]
gate = VisibilityGate(); times = []
for t in range(n):
    fr = [max(t - i, 0) for i in range(8)]
    start = time.perf_counter(); gate.vetoed(d[f"pred{t}"], [scans[i] for i in fr], [poses[i] for i in fr]); times.append(time.perf_counter() - start)
print(sys.argv[1], "points/scan", int(np.mean([len(s.points) for s in scans])), "flagged/scan", int(np.mean([d[f'pred{t}'].sum() for t in range(n)])), "gate s/window median", round(float(np.median(times[8:])), 3), "max", round(max(times), 3))
