"""Offline: does a visibility gate (a flag needs a past ray through the point) cut the network's
false alarms? gate.py SEQ DUMP.npz [EL_RES_DEG]"""
import sys
import numpy as np
from scipy.spatial import cKDTree
from staticmap.datasets import open_sequence
from mambamos.labels import MOS_MOVING, mos_classes

seq_path, dump = sys.argv[1], sys.argv[2]
import os
MARGIN_A, MARGIN_B = float(os.environ.get("MA", 0.3)), float(os.environ.get("MB", 0.02))
AZN = int(os.environ.get("AZN", 1))
ROWN = int(os.environ.get("ROWN", 0))
def beam_gap(p):
    r = np.linalg.norm(p, axis=1); el = np.degrees(np.arcsin(p[:, 2] / np.maximum(r, 1e-9)))[r > 2]
    h, edges = np.histogram(el, bins=np.arange(-40, 30, 0.05))
    occ = h > max(2, 0.002 * len(el)); d = np.diff(np.concatenate([[0], occ.astype(int), [0]]))
    c = (edges[np.flatnonzero(d == 1)] + edges[np.flatnonzero(d == -1)]) / 2
    return float(np.median(np.diff(c)))
az_res = np.radians(0.4)
seq = open_sequence(seq_path)
poses = np.asarray(seq.poses)
d = np.load(dump)
n = len(seq)
pts = [d[f"pts{f}"].astype(np.float64) for f in range(n)]
el_res = np.radians(float(sys.argv[3]) if len(sys.argv) > 3 else beam_gap(pts[n // 2]))
print('el_res deg', np.degrees(el_res))
pred = [d[f"pred{f}"] for f in range(n)]
lab = [d[f"lab{f}"] for f in range(n)]

def spherical(p):
    r = np.linalg.norm(p, axis=1)
    az = np.arctan2(p[:, 1], p[:, 0])
    el = np.arcsin(np.clip(p[:, 2] / np.maximum(r, 1e-9), -1, 1))
    return r, az, el

EL0 = np.radians(-35)
ROWS, COLS = int(np.radians(60) / el_res) + 1, int(2 * np.pi / az_res) + 1

def image(p):
    r, az, el = spherical(p)
    row = np.clip(((el - EL0) / el_res).astype(int), 0, ROWS - 1)
    col = ((az + np.pi) / az_res).astype(int) % COLS
    img = np.full(ROWS * COLS, np.inf)
    np.minimum.at(img, row * COLS + col, r)
    return img.reshape(ROWS, COLS)

imgs = [image(p) for p in pts]
trees = [cKDTree(pts[f] @ poses[f][:3, :3].T + poses[f][:3, 3]) for f in range(n)]

def evidence(t, q_world, past):
    free = np.zeros(len(q_world), int)
    occ = np.zeros(len(q_world), bool)
    for s in past:
        T = np.linalg.inv(poses[s])
        q = q_world @ T[:3, :3].T + T[:3, 3]
        r, az, el = spherical(q)
        row = ((el - EL0) / el_res).astype(int)
        col = ((az + np.pi) / az_res).astype(int) % COLS
        inside = (row >= 0) & (row < ROWS)
        rr = np.where(inside, row, 0)
        # the pixel and its azimuth neighbours: every return there lies beyond the point
        beyond = np.ones(len(q), bool); seen = np.zeros(len(q), bool)
        for dc in range(-AZN, AZN + 1):
          for dr in range(-ROWN, ROWN + 1):
            v = imgs[s][np.clip(rr + dr, 0, ROWS - 1), (col + dc) % COLS]
            seen |= np.isfinite(v)
            beyond &= ~np.isfinite(v) | (v > r + MARGIN_A + MARGIN_B * r)
        free += inside & seen & beyond
        dist, _ = trees[s].query(q_world, distance_upper_bound=0.3)
        occ |= np.isfinite(dist)
    return free, occ

tot = {}
for t in range(n):
    if lab[t] is None:
        continue
    cls = mos_classes(lab[t]); moving = cls == MOS_MOVING; static = (cls != MOS_MOVING) & (cls != 0)
    p = pred[t]
    past = sorted({max(t - i, 0) for i in range(1, 8)} - {t})
    idx = np.flatnonzero(p)
    W = pts[t][idx] @ poses[t][:3, :3].T + poses[t][:3, 3]
    if past:
        free, occ = evidence(t, W, past)
    else:  # no older scan: the gate has nothing to say
        free, occ = np.full(len(idx), 9), np.ones(len(idx), bool)
    variants = {"net": p}
    if True:
        keep_c = {}
        if len(idx):
            from scipy.sparse import coo_matrix
            from scipy.sparse.csgraph import connected_components
            pairs = cKDTree(W).query_pairs(float(os.environ.get("CR", 0.5)), output_type="ndarray")
            g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(idx),) * 2)
            _, comp = connected_components(g, directed=False)
            fc = np.bincount(comp, weights=(free >= 1)); nc = np.bincount(comp)
            # vacated: older points near the cluster whose place scan t sees through
            vac = np.zeros(len(nc))
            Tt = np.linalg.inv(poses[t]); ctree = cKDTree(W)
            DB = float(os.environ.get("DB", 1.0))
            for s_ in past:
                Ws = pts[s_] @ poses[s_][:3, :3].T + poses[s_][:3, 3]
                dist, near = ctree.query(Ws, distance_upper_bound=DB)
                m = np.isfinite(dist)
                if not m.any():
                    continue
                q = Ws[m] @ Tt[:3, :3].T + Tt[:3, 3]
                r, az, el = spherical(q)
                row = ((el - EL0) / el_res).astype(int); col = ((az + np.pi) / az_res).astype(int) % COLS
                inside = (row >= 0) & (row < ROWS); rr = np.where(inside, row, 0)
                beyond = np.ones(len(q), bool); seen = np.zeros(len(q), bool)
                for dc in range(-AZN, AZN + 1):
                    for dr in range(-ROWN, ROWN + 1):
                        v = imgs[t][np.clip(rr + dr, 0, ROWS - 1), (col + dc) % COLS]
                        seen |= np.isfinite(v); beyond &= ~np.isfinite(v) | (v > r + MARGIN_A + MARGIN_B * r)
                vacated = inside & seen & beyond
                vac += np.bincount(comp[near[m][vacated]], minlength=len(nc))
            for share in (0.02, 0.05, 0.1, 0.2):
                ok = (fc >= np.maximum(3, share * nc))
                keep_c[f"E:{share}"] = (ok | (vac >= np.maximum(3, share * nc)))[comp]
                keep_c[f"C:{share}"] = ok[comp]
                pmv = d[f"pm{t}"][idx].astype(np.float32)
                for tau in (0.8, 0.9, 0.95):
                    keep_c[f"D:{share},{tau}"] = ok[comp] | (pmv >= tau)
        else:
            keep_c = {f"{k}:{share}{x}": np.zeros(0, bool) for share in (0.02, 0.05, 0.1, 0.2) for k, x in (("C", ""), ("E", ""), ("D", ",0.8"), ("D", ",0.9"), ("D", ",0.95"))}
        for name, keep in {**keep_c, "A:free>=1": free >= 1, "A:free>=2": free >= 2, "B:free|~occ": (free >= 1) | ~occ}.items():
            g = np.zeros_like(p); g[idx[keep]] = True; variants[name] = g
    for name, g in variants.items():
        a = tot.setdefault(name, np.zeros(4))
        a += [(g & moving).sum(), (g & static).sum(), (~g & moving).sum(), static.sum()]
for name, (tp, fp, fn, st) in tot.items():
    print(f"{name:14s} IoU {100*tp/(tp+fp+fn):6.2f} recall {100*tp/(tp+fn):6.2f} SA {100*(1-fp/st):6.2f} fp {int(fp)} tp {int(tp)}")

if os.environ.get("BREAKDOWN"):
    import collections
    from pathlib import Path
    acc = collections.Counter(); base = collections.Counter()
    for t in range(1, n):
        seg = np.fromfile(Path(seq_path) / "lidarseg" / f"{t:06d}.lidarseg", np.uint8)
        cls = mos_classes(lab[t]); static = (cls != MOS_MOVING) & (cls != 0)
        p = pred[t]; idx = np.flatnonzero(p)
        W = pts[t][idx] @ poses[t][:3, :3].T + poses[t][:3, 3]
        past = sorted({max(t - i, 0) for i in range(1, 8)} - {t})
        free, occ = evidence(t, W, past)
        g = np.zeros_like(p); g[idx[free >= 1]] = True
        r = np.linalg.norm(pts[t][:, :2], axis=1)
        for m, c in ((g & static, acc), (p & static, base)):
            for k, rr in zip(seg[m], r[m]):
                c[(int(k), int(min(rr // 5, 4)) * 5)] += 1
    for key, v in sorted(base.items(), key=lambda kv: -kv[1])[:15]:
        print("class, range", key, "net", v, "gated", acc[key])
