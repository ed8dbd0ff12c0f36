"""Dump per-point predictions (moving prob) + labels for a sequence and weights, for diagnosis.

    predict_dump.py WEIGHTS SEQ OUT.npz [EGO]

EGO (auto, box, off): the network reads the scans through the sensor-frame crop of `mambamos
predict`; cropped points are dumped as not flagged (probability 0). Without it: every return."""
import sys
import time

import numpy as np
import torch

torch.set_num_threads(1)
from mambamos.checkpoint import load_model
from mambamos.data import window_frames
from mambamos.frontend import sensor_cropped, window_poses
from mambamos.inference.predict import predict_window
from mambamos.labels import MOS_MOVING
from staticmap.datasets import open_sequence

weights, seq_path, out = sys.argv[1], sys.argv[2], sys.argv[3]
ego = sys.argv[4] if len(sys.argv) > 4 else None
model = load_model(weights)
seq = open_sequence(seq_path)
view = sensor_cropped(seq, ego)
poses = window_poses(view, None, progress=False)
res = {}
t = time.time()
for f in range(len(seq)):
    fr = window_frames(f, model.config.num_scans)
    window = [view[i] for i in fr]
    probs = predict_window(model, window, [poses[i] for i in fr])[0]
    scan = seq[f]
    pred, pm = np.argmax(probs, 1) == MOS_MOVING, probs[:, MOS_MOVING]
    if view is not seq and window[0].kept is not None:
        full_pred, full_pm = np.zeros(len(window[0].kept), bool), np.zeros(len(window[0].kept))
        full_pred[window[0].kept], full_pm[window[0].kept] = pred, pm
        pred, pm = (full_pred, full_pm) if scan.kept is None else (full_pred[scan.kept], full_pm[scan.kept])
    res[f"pred{f}"] = pred
    res[f"pm{f}"] = pm.astype(np.float16)
    res[f"lab{f}"] = scan.labels
    res[f"pts{f}"] = scan.points.astype(np.float32)
np.savez_compressed(out, **res)
print(weights, seq_path, ego, len(seq), round(time.time() - t), "s")
