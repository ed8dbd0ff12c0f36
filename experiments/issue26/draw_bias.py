"""Issue 26: which drawn composition candidates get placed (kind, cruise speed, stop-and-go, crossing,
lateral offset), placed vs drawn, for one or more seeds of a composition config.

    PYTHONPATH=. python experiments/issue26/draw_bias.py --seeds 901 --movers 18 --standing 8 \
        [--kinds car,van,...] [--poses POSES] [--background DIR] [--csv out.csv]

With the old composition (a whole new object per try, ``CompositedSequence._clear``) every
candidate checked is a row; with the new one (``composite_draw``: the draw fixed, only its
placement retried) every draw is a row (``sequence.draws``), with the tries it took. Stop-and-go:
old, whether the profile stops within the drive; new, the drawn flag.
"""

from __future__ import annotations

import argparse
import csv
import logging
from collections import defaultdict

import numpy as np

from staticmap.datasets import open_sequence
from staticmap.io.kitti import read_kitti_poses
from staticmap.simulation import agents
from staticmap.simulation import composite as comp
from staticmap.simulation.composite_objects import KINDS

ROWS: list[dict] = []


def describe(mover, placed: bool) -> dict:
    speed = np.diff(mover.distance) / agents._DT
    moving = bool(mover.distance[-1] > 0)
    return {
        "seed": None,
        "instance": mover.instance,
        "kind": mover.kind,
        "moving": moving,
        "cruise": float(speed.max()) if moving else 0.0,
        "stop_and_go": bool(moving and speed.min() < 0.5 * speed.max()),
        "crossing": bool(moving and mover.along is None),
        "crossed": bool(moving and mover.along is None),
        "offset": float(mover.offset) if mover.along is not None else float("nan"),
        "placed": placed,
    }


def patch() -> bool:
    """Log the old composition's candidates; False for the new one (it keeps its own records)."""
    original = getattr(comp.CompositedSequence, "_clear", None)
    if original is None:
        return False

    def logged(self, mover, radius):
        result = original(self, mover, radius)
        ROWS.append(describe(mover, bool(result)))
        return result

    comp.CompositedSequence._clear = logged
    return True


def overlaps(sequence) -> int:
    """Pairs of inserted objects whose footprints (circles along the longer side of the x/y box,
    as composite_place's) overlap at a scan time; for the old composition too."""
    worlds = []
    for mover in sequence.movers:
        xy = np.concatenate([v[:, :2] for v, _ in mover.parts])
        low, high = xy.min(0), xy.max(0)
        a = int(np.argmax(high - low))
        n = max(1, int(np.ceil(2 * (high[a] - low[a]) / max(high[1 - a] - low[1 - a], 0.1))))
        spacing = (high[a] - low[a]) / n
        centres = np.empty((n, 2))
        centres[:, a] = low[a] + spacing * (np.arange(n) + 0.5)
        centres[:, 1 - a] = (low[1 - a] + high[1 - a]) / 2
        radius = np.hypot((high[1 - a] - low[1 - a]) / 2, spacing / 2)
        poses = [mover.pose(float(t)) for t in sequence.timestamps]
        world = np.stack([
            p + np.c_[np.cos(y) * centres[:, 0] - np.sin(y) * centres[:, 1],
                      np.sin(y) * centres[:, 0] + np.cos(y) * centres[:, 1]]
            for p, y in poses])
        worlds.append((world, radius))
    pairs = 0
    for i in range(len(worlds)):
        for j in range(i):
            (a, ra), (b, rb) = worlds[i], worlds[j]
            apart = np.linalg.norm(a[:, :, None] - b[:, None], axis=-1)
            pairs += bool(np.any(apart < ra + rb))
    return pairs


def quantiles(values: list[float]) -> str:
    if not values:
        return "-"
    q = np.quantile(values, [0.1, 0.5, 0.9])
    return f"{q[0]:.1f}/{q[1]:.1f}/{q[2]:.1f}"


def table(rows: list[dict]) -> None:
    movers = [r for r in rows if r["moving"]]
    drawn, placed = movers, [r for r in movers if r["placed"]]
    print(f"moving candidates drawn {len(drawn)}, placed {len(placed)}")
    print(f"{'kind':9s} {'drawn%':>7s} {'placed%':>8s} {'accept%':>8s} {'n_pl':>5s} "
          f"{'cruise q10/50/90 drawn':>24s} {'placed':>16s}")
    for kind in list(KINDS) + ["all"]:
        d = [r for r in drawn if kind in ("all", r["kind"])]
        p = [r for r in placed if kind in ("all", r["kind"])]
        if not d:
            continue
        print(f"{kind:9s} {100 * len(d) / len(drawn):7.1f} {100 * len(p) / max(len(placed), 1):8.1f} "
              f"{100 * len(p) / len(d):8.1f} {len(p):5d} {quantiles([r['cruise'] for r in d]):>24s} "
              f"{quantiles([r['cruise'] for r in p]):>16s}")
    for name, key in (("crossing", "crossing"), ("stop-and-go", "stop_and_go")):
        d = np.mean([r[key] for r in drawn]) if drawn else np.nan
        key_placed = "crossed" if key == "crossing" and "crossed" in rows[0] else key
        p = np.mean([r[key_placed] for r in placed]) if placed else np.nan
        print(f"{name}: drawn {100 * d:.0f} %, placed {100 * p:.0f} %")
    band = defaultdict(lambda: [0, 0])
    for r in drawn:
        lo = next(b for b in (8, 4, 2, 1, 0.5, 0) if r["cruise"] >= b)
        band[lo][0] += 1
        band[lo][1] += r["placed"]
    print("cruise band: drawn / placed / accept%: " + ", ".join(
        f">={b}: {n}/{k}/{100 * k / n:.0f}" for b, (n, k) in sorted(band.items())))
    along = [r for r in placed if not r.get("crossed", r["crossing"])]
    offs = defaultdict(lambda: [0, 0])
    for r in along:
        lo = next((b for b in (12, 8, 5, 3, 0) if abs(r["offset"]) >= b), "placed-none")
        offs[lo][0] += 1
        offs[lo][1] += r["placed"]
    print("placed along, |offset| band: count / placed: " + ", ".join(
        f">={b} m: {n}/{k}" for b, (n, k) in sorted(offs.items())))
    standing = [r for r in rows if not r["moving"]]
    print(f"standing candidates drawn {len(standing)}, placed {sum(r['placed'] for r in standing)}")
    if "tries" in rows[0]:
        tries = [r["tries"] for r in movers if r["placed"]]
        print(f"placement tries of placed movers: median {np.median(tries):.0f}, max {max(tries)}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--background", default="/work/shared/data/kitti360_drive")
    parser.add_argument("--poses", default="/work/runs26b/k360_poses/poses.txt")
    parser.add_argument("--seeds", default="901")
    parser.add_argument("--movers", type=int, default=18)
    parser.add_argument("--standing", type=int, default=8)
    parser.add_argument("--kinds", default=",".join(KINDS))
    parser.add_argument("--csv")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    old = patch()
    background = open_sequence(args.background)
    poses = read_kitti_poses(args.poses)
    for seed in [int(s) for s in args.seeds.split(",")]:
        start = len(ROWS)
        config = comp.CompositeConfig(seed=seed, movers=args.movers, standing=args.standing,
                                      kinds=args.kinds.split(","), ignore_beyond=50)
        sequence = comp.CompositedSequence(background, poses, config)
        print(f"placed objects overlapping another at some scan time: {overlaps(sequence)} pairs")
        if not old:
            ROWS.extend({**d, "moving": not d["standing"],
                         "offset": float("nan") if d["offset"] is None else d["offset"]}
                        for d in sequence.draws)
        for r in ROWS[start:]:
            r["seed"] = seed
        print(f"== seed {seed}")
        table(ROWS[start:])
    if len(args.seeds.split(",")) > 1:
        print("== all seeds")
        table(ROWS)
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=sorted({k for r in ROWS for k in r}))
            writer.writeheader()
            writer.writerows(ROWS)


if __name__ == "__main__":
    main()
