import sys, numpy as np, torch
from mambamos.checkpoint import load_model
from mambamos.data import window_frames
from mambamos.frontend import sensor_cropped, window_poses
from mambamos.inference.predict import predict_window
from mambamos.labels import MOS_MOVING, mos_classes
from staticmap.datasets import open_sequence
torch.set_num_threads(1)
model = load_model(sys.argv[2] if len(sys.argv) > 2 else "default")
p = sys.argv[1]; seq = open_sequence(p); view = sensor_cropped(seq, "auto")
poses = window_poses(view, None, progress=False)
bins = [0, 3, 5, 7, 10, 20, 100]; acc = {}
for f in range(0, len(seq)):
    fr = window_frames(f, 8); win = [view[i] for i in fr]
    pr = np.argmax(predict_window(model, win, [poses[i] for i in fr])[0], 1) == MOS_MOVING
    kept = win[0].kept
    seg = np.fromfile(f"{p}/lidarseg/{f:06d}.lidarseg", np.uint8)
    seg = seg if kept is None else seg[kept]
    r = np.linalg.norm(win[0].points[:, :2], axis=1)
    b = np.digitize(r, bins) - 1
    for c in (9, 17, 25, 28, 30):
        for k in range(len(bins) - 1):
            m = (seg == c) & (b == k)
            a = acc.setdefault((c, k), [0, 0]); a[0] += m.sum(); a[1] += pr[m].sum()
for c in (9, 17, 25, 28, 30):
    print(c, " ".join(f"{bins[k]}-{bins[k+1]}m: {acc[(c,k)][1]}/{acc[(c,k)][0]}" for k in range(len(bins)-1)))
