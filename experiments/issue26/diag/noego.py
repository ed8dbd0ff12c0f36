import sys

import numpy as np
import torch

torch.set_num_threads(1)
from dataclasses import replace

from mambamos.checkpoint import load_model
from mambamos.data import window_frames
from mambamos.inference.predict import predict_window
from staticmap.datasets import open_sequence
from mambamos.labels import MOS_MOVING, mos_classes

w, sp = sys.argv[1], sys.argv[2]; mode = sys.argv[3]  # drop | keep
model = load_model(w); seq = open_sequence(sp); poses = seq.poses
def scan(i):
    s = seq[i]
    if mode == "keep": return s
    seg = np.fromfile(f"{sp}/lidarseg/{i:06d}.lidarseg", np.uint8); k = seg != 31
    return replace(s, points=s.points[k], intensity=None if s.intensity is None else s.intensity[k], labels=s.labels[k])
c = dict(tp=0, fp=0, fn=0, st=0, near=0, nearfp=0)
for f in range(len(seq)):
    fr = window_frames(f, 8); sc = [scan(i) for i in fr]
    p = np.argmax(predict_window(model, sc, [poses[i] for i in fr])[0], 1) == MOS_MOVING
    cl = mos_classes(sc[0].labels); mv = cl == MOS_MOVING; st = (cl != 0) & ~mv
    r = np.linalg.norm(sc[0].points, axis=1)
    c["tp"] += int((p & mv).sum()); c["fp"] += int((p & st).sum()); c["fn"] += int((~p & mv).sum()); c["st"] += int(st.sum())
    c["near"] += int((st & (r < 5)).sum()); c["nearfp"] += int((p & st & (r < 5)).sum())
print(w, mode, "IoU %.2f recall %.2f SA %.2f static<5m flagged %.2f%%" % (100*c["tp"]/(c["tp"]+c["fp"]+c["fn"]), 100*c["tp"]/(c["tp"]+c["fn"]), 100-100*c["fp"]/c["st"], 100*c["nearfp"]/c["near"]))
