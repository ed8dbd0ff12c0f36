# the package gate on dumps: IoU / recall / SA, every 2nd window; env: GATE_* overrides of GateConfig
import os, sys, numpy as np
from types import SimpleNamespace
from staticmap.datasets import open_sequence
from mambamos.labels import MOS_MOVING, mos_classes
from mambamos.inference.visibility import GateConfig, VisibilityGate
over = {k[5:].lower(): float(v) for k, v in os.environ.items() if k.startswith("GATE_")}
cfg = GateConfig(**{k: (int(v) if k == "min_points" else v) for k, v in over.items()})
for seq_path, dump in zip(sys.argv[1::2], sys.argv[2::2]):
    seq = open_sequence(seq_path); d = np.load(dump); poses = np.asarray(seq.poses); n = len(seq)
    scans = [SimpleNamespace(index=f, points=d[f"pts{f}"].astype(np.float64)) for f in range(n)]
    gate = VisibilityGate(cfg); acc = np.zeros((2, 4))
    for t in range(0, n, int(os.environ.get("STEP", 1))):
        fr = [max(t - i, 0) for i in range(8)]
        pred = d[f"pred{t}"]; cls = mos_classes(d[f"lab{t}"]); mov = cls == MOS_MOVING; st = (cls != MOS_MOVING) & (cls != 0)
        g = pred.copy(); g[gate.vetoed(pred, [scans[i] for i in fr], [poses[i] for i in fr])] = False
        for j, p in enumerate((pred, g)):
            acc[j] += [(p & mov).sum(), (p & st).sum(), (~p & mov).sum(), st.sum()]
    print(os.path.basename(seq_path), " | ".join(f"{100*tp/(tp+fp+fn):.2f} / {100*tp/(tp+fn):.2f} / {100*(1-fp/s):.2f}" for tp, fp, fn, s in acc))
