"""Where a network misses the movers of a sequence: recall by range, class and points per object.

python experiments/issue28/recall_breakdown.py SEQ PRED [PRED...]   (PRED: mambamos predict --out)
"""

import sys
from pathlib import Path

import numpy as np

from staticmap.datasets import open_sequence

NAMES = {
    252: "car",
    253: "cyclist",
    254: "person",
    255: "motorcyclist",
    256: "other",
    257: "bus",
    258: "truck",
    259: "other-vehicle",
}


def rows(sequence, pred: Path):
    out = []
    for i in range(len(sequence)):
        scan = sequence[i]
        sem = scan.labels & 0xFFFF
        inst = scan.labels >> 16
        flag = np.fromfile(pred / "predictions" / f"{i:06d}.label", dtype=np.uint32) & 0xFFFF
        moving = (sem >= 250) & (sem < 260)
        rng = np.linalg.norm(scan.points[:, :2], axis=1)
        for k in np.unique(inst[moving]):
            m = moving & (inst == k)
            out.append(
                (
                    i,
                    int(np.bincount(sem[m]).argmax()),
                    float(np.median(rng[m])),
                    int(m.sum()),
                    int((flag[m] == 251).sum()),
                )
            )
    return np.array(out, dtype=float)


def report(name: str, r: np.ndarray) -> None:
    hit, n = r[:, 4], r[:, 3]
    print(
        f"{name}: recall {100 * hit.sum() / n.sum():.1f} % of {int(n.sum())} points, "
        f"{len(r)} object-scans"
    )
    for lo, hi in ((0, 10), (10, 20), (20, 30), (30, 50), (50, 80)):
        s = (r[:, 2] >= lo) & (r[:, 2] < hi)
        if s.any():
            print(
                f"  range {lo}-{hi} m: {100 * hit[s].sum() / n[s].sum():5.1f} % of {int(n[s].sum())}"
            )
    for c in np.unique(r[:, 1]):
        s = r[:, 1] == c
        print(
            f"  {NAMES.get(int(c), int(c))}: {100 * hit[s].sum() / n[s].sum():5.1f} % of {int(n[s].sum())}"
        )
    for lo, hi in ((1, 10), (10, 30), (30, 100), (100, 10**6)):
        s = (n >= lo) & (n < hi)
        if s.any():
            print(
                f"  objects of {lo}-{hi} points: {100 * hit[s].sum() / n[s].sum():5.1f} % of "
                f"{int(n[s].sum())} ({int(s.sum())} object-scans, "
                f"{100 * (hit[s] == 0).mean():.0f} % wholly missed)"
            )
    s = r[:, 0] < 2
    print(
        f"  first two scans: {100 * hit[s].sum() / max(n[s].sum(), 1):5.1f} % of {int(n[s].sum())}"
    )


if __name__ == "__main__":
    seq = open_sequence(sys.argv[1])
    for p in sys.argv[2:]:
        report(p, rows(seq, Path(p)))
