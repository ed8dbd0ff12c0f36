import sys, numpy as np, torch
from scipy.spatial import cKDTree
from mambamos.checkpoint import load_model
from mambamos.data import scans_to_current_frame, window_frames
from mambamos.frontend import sensor_cropped, window_poses
from mambamos.inference.predict import predict_window
from mambamos.labels import MOS_MOVING, mos_classes
from staticmap.datasets import open_sequence
torch.set_num_threads(2)
model = load_model(sys.argv[2] if len(sys.argv) > 2 else "default")
seq = open_sequence(sys.argv[1]); view = sensor_cropped(seq, "auto")
poses = window_poses(view, None, progress=False)
bins = [0, 0.1, 0.2, 0.3, 0.5, 1.0, 100]
acc = np.zeros((2, len(bins)-1, 2))  # near/far, novelty bin, [count, flagged]
for f in range(2, len(seq), 2):
    fr = window_frames(f, model.config.num_scans)
    win = [view[i] for i in fr]
    probs = predict_window(model, win, [poses[i] for i in fr])[0]
    pred = np.argmax(probs, 1) == MOS_MOVING
    pts = scans_to_current_frame(win, [poses[i] for i in fr])
    tree = cKDTree(np.concatenate(pts[1:]))
    cur = pts[0]
    lab = win[0].labels
    cls = mos_classes(lab)
    st = (cls != MOS_MOVING) & (cls != 0)
    d, _ = tree.query(cur[st], k=1)
    r = np.linalg.norm(win[0].points[st][:, :2], axis=1)
    b = np.clip(np.digitize(d, bins) - 1, 0, len(bins)-2)
    for ni, sel in enumerate([r < 7, r >= 7]):
        for k in range(len(bins)-1):
            m = sel & (b == k)
            acc[ni, k, 0] += m.sum(); acc[ni, k, 1] += pred[st][m].sum()
for ni, name in enumerate(["<7m", ">=7m"]):
    for k in range(len(bins)-1):
        c, fl = acc[ni, k]
        print(f"{name} nearest old {bins[k]:.1f}-{bins[k+1]:.1f} m: {int(c):8d} static pts ({100*c/acc[ni,:,0].sum():5.1f} %), flagged {100*fl/max(c,1):5.1f} %")
