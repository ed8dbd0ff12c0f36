"""Scan-uniform voxel representatives: thin every scan to one point per (voxel, scan) first."""
import sys, numpy as np, torch
from mambamos.checkpoint import load_model
from mambamos.data import scans_to_current_frame, window_frames, window_to_point, unit_intensity
from mambamos.frontend import sensor_cropped, window_poses
from mambamos.labels import MOS_MOVING, mos_classes
from staticmap.datasets import open_sequence
torch.set_num_threads(1)

def predict_uniform(model, win, poses, seed=0):
    gs = model.config.grid_size
    pts = scans_to_current_frame(win, poses)
    rng = np.random.default_rng(seed)
    thin_p, thin_i, keys0 = [], [], None
    for i, (p, s) in enumerate(zip(pts, win)):
        cells = np.floor(p / gs).astype(np.int64)
        key = (cells[:, 0] << 42) + (cells[:, 1] << 21) + cells[:, 2]
        order = rng.permutation(len(p))
        _, first = np.unique(key[order], return_index=True)
        keep = order[first]
        thin_p.append(p[keep]); thin_i.append(unit_intensity(s.intensity, len(p))[keep])
        if i == 0:
            keys0, inv0 = key, None
            cur_keep_keys = key[keep]
    point, inverse = window_to_point(thin_p, thin_i, grid_size=gs, num_scans=model.config.num_scans,
                                     generator=torch.Generator().manual_seed(seed), mode="random")
    with torch.inference_mode():
        logits = model(point)
    pred_vox = (torch.argmax(logits, 1) == MOS_MOVING).numpy()
    cur_pred = pred_vox[inverse[: len(thin_p[0])].numpy()]  # per thinned current point
    order = np.argsort(cur_keep_keys)
    pos = np.searchsorted(cur_keep_keys[order], keys0)
    return cur_pred[order[pos]]

if __name__ == "__main__":
    from mambamos.inference.predict import predict_window
    model = load_model(sys.argv[2] if len(sys.argv) > 2 else "default")
    seq = open_sequence(sys.argv[1]); view = sensor_cropped(seq, "auto")
    poses = window_poses(view, None, progress=False)
    step = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    c = {m: [0, 0, 0, 0, 0] for m in ("random", "uniform")}  # tp fp fn static near-static-flag
    for f in range(0, len(seq), step):
        fr = window_frames(f, 8); win = [view[i] for i in fr]; wp = [poses[i] for i in fr]
        cls = mos_classes(win[0].labels); mv = cls == MOS_MOVING; st = (cls != MOS_MOVING) & (cls != 0)
        for m in c:
            pr = (np.argmax(predict_window(model, win, wp)[0], 1) == MOS_MOVING) if m == "random" else predict_uniform(model, win, wp)
            c[m][0] += (pr & mv).sum(); c[m][1] += (pr & st).sum(); c[m][2] += (~pr & mv).sum(); c[m][3] += st.sum()
    for m, (tp, fp, fn, ns, _) in c.items():
        print(f"{sys.argv[1].split('/')[-1]} {m}: IoU {100*tp/max(tp+fp+fn,1):.2f} recall {100*tp/max(tp+fn,1):.2f} SA {100*(1-fp/max(ns,1)):.2f}")
