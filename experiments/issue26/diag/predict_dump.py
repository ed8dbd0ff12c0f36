"""Dump per-point predictions (moving prob) + labels for a sequence and weights, for diagnosis."""
import sys
import time

import numpy as np
import torch

torch.set_num_threads(1)
from mambamos.checkpoint import load_model
from mambamos.data import window_frames
from mambamos.frontend import window_poses
from mambamos.inference.predict import predict_window
from staticmap.datasets import open_sequence
from mambamos.labels import MOS_MOVING

weights, seq_path, out = sys.argv[1], sys.argv[2], sys.argv[3]
model = load_model(weights)
seq = open_sequence(seq_path)
poses = window_poses(seq, None, progress=False)
res = {}
t = time.time()
for f in range(len(seq)):
    fr = window_frames(f, model.config.num_scans)
    probs = predict_window(model, [seq[i] for i in fr], [poses[i] for i in fr])[0]
    scan = seq[f]
    res[f"pred{f}"] = (np.argmax(probs, 1) == MOS_MOVING)
    res[f"pm{f}"] = probs[:, MOS_MOVING].astype(np.float16)
    res[f"lab{f}"] = scan.labels
    res[f"pts{f}"] = scan.points.astype(np.float32)
np.savez_compressed(out, **res)
print(weights, seq_path, len(seq), round(time.time() - t), "s")
