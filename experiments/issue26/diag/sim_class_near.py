import sys, numpy as np, torch
from mambamos.checkpoint import load_model
from mambamos.data import window_frames
from mambamos.frontend import sensor_cropped, window_poses
from mambamos.inference.predict import predict_window
from mambamos.labels import MOS_MOVING, mos_classes
from staticmap.datasets import open_sequence
torch.set_num_threads(2)
model = load_model(sys.argv[2] if len(sys.argv) > 2 else "default")
seq = open_sequence(sys.argv[1]); view = sensor_cropped(seq, "auto")
poses = window_poses(view, None, progress=False)
acc = {}; per = []
tp=fp=fn=0
for f in range(1, len(seq), int(sys.argv[3]) if len(sys.argv) > 3 else 2):
    fr = window_frames(f, model.config.num_scans); win = [view[i] for i in fr]
    pred = np.argmax(predict_window(model, win, [poses[i] for i in fr])[0], 1) == MOS_MOVING
    lab = win[0].labels; sem = lab & 0xFFFF; cls = mos_classes(lab)
    mv = cls == MOS_MOVING; st = (cls != MOS_MOVING) & (cls != 0)
    tp += (pred & mv).sum(); fp += (pred & st).sum(); fn += (~pred & mv).sum()
    r = np.linalg.norm(win[0].points[:, :2], axis=1)
    per.append((f, int((pred & st).sum())))
    for c in np.unique(sem[st]):
        m = st & (sem == c) & (r < 7)
        a = acc.setdefault(int(c), [0, 0]); a[0] += m.sum(); a[1] += (pred & m).sum()
print("IoU %.2f SA-ish fp %d" % (100*tp/(tp+fp+fn), fp))
for c, (n, k) in sorted(acc.items(), key=lambda x: -x[1][1])[:8]:
    print(f"class {c}: {n} static pts <7m, flagged {100*k/max(n,1):.1f} %")
print(sorted(per, key=lambda x: -x[1])[:5])
