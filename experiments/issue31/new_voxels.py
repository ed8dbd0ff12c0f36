"""What the voxels that appear after the first circuit are: per scan window, how many new 0.1 m
voxels, their range from the sensor, height, and the share holding a moving (ground-truth)
point. Keys only, no mapper (the crop is the online default's)."""

import sys

import numpy as np

import staticmap
from mambamos.labels import is_moving
from staticmap.crop.view import crop_mask
from staticmap.integrator.keys import voxel_keys
from staticmap.pipeline.online_config import OnlineConfig

seq = staticmap.open_sequence(sys.argv[1])
n = int(sys.argv[2])
crop = OnlineConfig().crop
known = np.zeros(0, np.int64)
rows = []
for i in range(n):
    s = seq[i]
    keep = crop_mask(s.points, crop)
    pts = s.points[keep]
    pose = seq.poses[i]
    world = pts @ pose[:3, :3].T + pose[:3, 3]
    keys = voxel_keys(world, 0.1)
    moving = is_moving(s.labels[keep]) if s.labels is not None else np.zeros(len(pts), bool)
    rng = np.linalg.norm(pts[:, :2], axis=1)
    at = np.searchsorted(known, keys)
    at = np.minimum(at, max(len(known) - 1, 0))
    new = (known[at] != keys) if len(known) else np.ones(len(keys), bool)
    uk, first = np.unique(keys[new], return_index=True)
    idx = np.flatnonzero(new)[first]
    # a new voxel is a mover's if any of its points this scan is moving
    mov_keys = np.unique(keys[new & moving])
    rows.append((i, len(uk), np.isin(uk, mov_keys).sum(), rng[idx], world[idx, 2] - pose[2, 3],
                 pts[idx, 2]))
    known = np.union1d(known, uk)
    if (i + 1) % 50 == 0:
        block = rows[-50:]
        cnt = sum(r[1] for r in block)
        mov = sum(r[2] for r in block)
        r_all = np.concatenate([r[3] for r in block])
        z_all = np.concatenate([r[5] for r in block])
        print(f"{i+1} total {len(known)} new/scan {cnt/50:.0f} moving {mov/cnt:.0%} "
              f"range p10/50/90 {np.percentile(r_all,[10,50,90]).round(1)} "
              f">40m {np.mean(r_all>40):.0%} >60m {np.mean(r_all>60):.0%} "
              f"z(sensor) p10/50/90 {np.percentile(z_all,[10,50,90]).round(1)}", flush=True)
