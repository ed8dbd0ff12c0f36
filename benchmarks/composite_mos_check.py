"""Issue 26's figures for MambaMOS weights side by side: the network alone, every window.

- nuScenes scenes (real moving labels, 2 Hz): moving IoU and recall against the scans' labels
  (252 moving, 9 static, 0 ignored), SA (static points not flagged) and the share of road,
  sidewalk and terrain points (lidarseg classes 24, 26, 27) flagged;
- a composited KITTI-360 sequence (``staticmap simulate --background``, a seed and object kinds
  never trained): IoU, SA;
- the raw KITTI-360 frames: flagged per scan, mean and max (KISS-ICP poses given);
- simulated sequences: IoU.

    python benchmarks/composite_mos_check.py --weights v4 default --nuscenes ../shared/data/nuscenes_0001 ...
        --composite runs/k360_eval901 --kitti360 ../shared/data/kitti360_drive --kitti360-poses POSES
        --sim data/sim/eval_900 data/sim/eval_901 [--stride 1] [--json out.json]
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np
from _common import machine

ROAD_CLASSES = (24, 26, 27)


def score_sequence(
    model,
    sequence,
    stride: int = 1,
    poses: np.ndarray | None = None,
    lidarseg: Path | None = None,
    ego: str | None = "auto",
    gates: dict | None = None,
) -> dict:
    """Counts over every ``stride``-th window of a sequence: moving TP/FP/FN, static and road points.

    The network reads the scans through the sensor-frame crop of ``mambamos predict``
    (``mambamos.frontend.sensor_cropped(sequence, ego)``); a cropped point counts as not flagged
    (label 0), and every point of the scan is scored. ``ego=None``: the scans as they are.
    ``gates``: name -> ``VisibilityGate`` or None (the network's flags as they are); each is
    scored on the same predictions and the result is by name (default: the network alone)."""
    from mambamos.data import window_frames
    from mambamos.frontend import sensor_cropped, window_poses
    from mambamos.inference.predict import predict_window
    from mambamos.labels import MOS_MOVING

    view = sensor_cropped(sequence, ego)
    poses = window_poses(view, poses, progress=False)
    variants = gates if gates is not None else {"network": None}
    tallies = {name: _Tally() for name in variants}
    for frame in range(0, len(sequence), stride):
        frames = window_frames(frame, model.config.num_scans)
        scan = sequence[frame]
        window = [view[i] for i in frames]
        window_poses_ = [poses[i] for i in frames]
        probs = predict_window(model, window, window_poses_)[0]
        seg = None
        if lidarseg is not None and scan.labels is not None:
            path = lidarseg / f"{frame:06d}.lidarseg"
            seg = np.fromfile(path, dtype=np.uint8)
            if len(seg) != len(scan.points):
                raise ValueError(f"{path}: {len(seg)} classes for {len(scan.points)} points")
        for name, gate in variants.items():
            gated = probs if gate is None else gate.gate(probs, window, window_poses_)
            predicted = np.argmax(gated, axis=1) == MOS_MOVING
            if view is not sequence and window[0].kept is not None:  # cropped: not flagged
                full = np.zeros(len(window[0].kept), bool)
                full[window[0].kept] = predicted
                predicted = full if scan.kept is None else full[scan.kept]
            tallies[name].add(predicted, scan.labels, seg)
    results = {name: tally.result() for name, tally in tallies.items()}
    return results if gates is not None else results["network"]


class _Tally:
    """Moving TP/FP/FN, static and road points flagged, and the share flagged per scan."""

    def __init__(self):
        self.counts = dict.fromkeys(
            ("tp", "fp", "fn", "static", "static_flagged", "road", "road_flagged"), 0
        )
        self.flagged: list[float] = []

    def add(self, predicted: np.ndarray, labels, seg) -> None:
        from mambamos.labels import MOS_MOVING, mos_classes

        counts = self.counts
        self.flagged.append(float(predicted.mean()) if len(predicted) else 0.0)
        if labels is None:
            return
        classes = mos_classes(labels)
        moving, static = classes == MOS_MOVING, (classes != MOS_MOVING) & (classes != 0)
        counts["tp"] += int((predicted & moving).sum())
        counts["fp"] += int((predicted & static).sum())
        counts["fn"] += int((~predicted & moving).sum())
        counts["static"] += int(static.sum())
        counts["static_flagged"] += int((predicted & static).sum())
        if seg is not None:
            road = np.isin(seg, ROAD_CLASSES)
            counts["road"] += int(road.sum())
            counts["road_flagged"] += int((predicted & road).sum())

    def result(self) -> dict:
        counts = self.counts
        result: dict = {
            "windows": len(self.flagged),
            "flagged_mean": 100 * float(np.mean(self.flagged)),
            "flagged_max": 100 * float(np.max(self.flagged)),
        }
        if counts["tp"] + counts["fn"] + counts["fp"]:
            result["iou"] = 100 * counts["tp"] / (counts["tp"] + counts["fp"] + counts["fn"])
            result["recall"] = 100 * counts["tp"] / max(counts["tp"] + counts["fn"], 1)
        if counts["static"]:
            result["sa"] = 100 * (1 - counts["static_flagged"] / counts["static"])
        if counts["road"]:
            result["road_flagged"] = 100 * counts["road_flagged"] / counts["road"]
        return result


# Seed 13 (the first runs') places no car on the KITTI-360 frames since objects near the sensor
# must stand on ground the background saw: it measured 0 of 0 points.
DISOCCLUSION_SEED = 17
# One car's share depends on the car drawn (seeds 17 / 19 / 20 / 28: 418 to a few thousand
# uncovered points, 0.97-4.37 % flagged by v4): the check pools these.
DISOCCLUSION_SEEDS = (17, 19, 20, 28)


def disocclusion(
    model, background, poses: np.ndarray, seed: int = DISOCCLUSION_SEED, gate=None
) -> dict:
    """One car composited into ``background`` (along its trajectory, no stops): how many of the real
    points it uncovered (``composite_shadow.uncovered_mask``) every window flags (``gate``: a
    ``VisibilityGate`` after the network, or None)."""
    from mambamos.inference.predict import predict_window
    from mambamos.labels import MOS_MOVING
    from staticmap.simulation.composite import CompositeConfig, CompositedSequence
    from staticmap.simulation.composite_shadow import uncovered_mask

    config = CompositeConfig(
        seed=seed,
        movers=1,
        standing=0,
        kinds=["car"],
        crossing=0.0,
        stop_and_go=0.0,
        ignore_beyond=50.0,
    )
    sequence = CompositedSequence(background, poses, config)
    if not sequence.movers:
        raise ValueError(
            f"disocclusion: seed {seed} places no car on {background.path}; try another seed"
        )
    scans = [sequence[i] for i in range(len(sequence))]
    num_scans = model.config.num_scans
    flagged = uncovered = 0
    for k in range(1, len(scans)):
        mask = uncovered_mask(sequence, scans[k].points, scans[k].labels, k, num_scans)
        if not mask.any():
            continue
        frames = [max(k - i, 0) for i in range(num_scans)]
        window, window_poses = [scans[i] for i in frames], [poses[i] for i in frames]
        probs = predict_window(model, window, window_poses)[0]
        if gate is not None:
            probs = gate.gate(probs, window, window_poses)
        flagged += int((np.argmax(probs[mask], axis=1) == MOS_MOVING).sum())
        uncovered += int(mask.sum())
    return {"uncovered": uncovered, "flagged": flagged, "share": 100 * flagged / max(uncovered, 1)}


def pooled_disocclusion(
    model, background, poses: np.ndarray, seeds=DISOCCLUSION_SEEDS, gate=None
) -> dict:
    """``disocclusion`` summed over one car of each seed (seeds that place none are skipped)."""
    flagged = uncovered = 0
    per_seed = {}
    for seed in seeds:
        try:
            # a gate per seed: its range images are that composite's
            fresh = None if gate is None else type(gate)(gate.config)
            result = disocclusion(model, background, poses, seed, fresh)
        except ValueError as error:
            logging.getLogger(__name__).warning("%s", error)
            continue
        per_seed[seed] = result
        flagged, uncovered = flagged + result["flagged"], uncovered + result["uncovered"]
    return {
        "uncovered": uncovered,
        "flagged": flagged,
        "share": 100 * flagged / max(uncovered, 1),
        "seeds": per_seed,
    }


def cell(result: dict, key: str) -> str:
    value = result.get(key)
    return "" if value is None else f"{value:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--weights", nargs="+", default=["default"])
    parser.add_argument("--nuscenes", nargs="*", type=Path, default=[])
    parser.add_argument("--composite", nargs="*", type=Path, default=[])
    parser.add_argument("--kitti360", type=Path)
    parser.add_argument(
        "--kitti360-poses", type=Path, help="KITTI poses of --kitti360 (staticmap poses)"
    )
    parser.add_argument("--sim", nargs="*", type=Path, default=[])
    parser.add_argument(
        "--disocclusion",
        action="store_true",
        help="also the disocclusion check on --kitti360 (one car passing, needs --kitti360-poses)",
    )
    parser.add_argument(
        "--disocclusion-seeds",
        type=int,
        nargs="+",
        default=list(DISOCCLUSION_SEEDS),
        help="one car of each seed, the shares pooled",
    )
    parser.add_argument(
        "--ego",
        choices=("auto", "box", "off", "none"),
        default="auto",
        help="the sensor-frame crop before the network, as mambamos predict's --ego (cropped "
        "points: not flagged); none: no crop at all (as the figures before 2026-12-23 20:30)",
    )
    parser.add_argument(
        "--gate",
        choices=("off", "on", "both"),
        default="off",
        help="the visibility gate after the network (mambamos.inference.visibility); both: "
        "each figure with and without it, from the same predictions",
    )
    parser.add_argument("--stride", type=int, default=1, help="every n-th window (1: every window)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--json", type=Path, help="also write every figure here")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)

    import torch

    from mambamos.checkpoint import load_model
    from staticmap.datasets import open_sequence
    from staticmap.io.kitti import read_kitti_poses

    torch.set_num_threads(args.threads)
    jobs: list[tuple[str, Path, dict]] = []
    jobs += [(f"nuScenes {p.name[-4:]}", p, {"lidarseg": p / "lidarseg"}) for p in args.nuscenes]
    jobs += [(f"composite {p.name}", p, {}) for p in args.composite]
    if args.kitti360 is not None:
        poses = None if args.kitti360_poses is None else read_kitti_poses(args.kitti360_poses)
        jobs.append(("KITTI-360 raw", args.kitti360, {"poses": poses}))
    jobs += [(f"sim {p.name}", p, {}) for p in args.sim]
    results: dict = {}
    started = time.time()
    from mambamos.inference.visibility import VisibilityGate

    gated = {"off": [False], "on": [True], "both": [False, True]}[args.gate]
    columns = [f"{w} + gate" if g else w for w in args.weights for g in gated]
    for weights in args.weights:
        model = load_model(weights)
        for name, path, extra in jobs:
            gates = {  # a gate per sequence: its range images are the sequence's
                f"{weights} + gate" if g else weights: VisibilityGate() if g else None
                for g in gated
            }
            scored = score_sequence(
                model,
                open_sequence(path),
                args.stride,
                ego=None if args.ego == "none" else args.ego,
                gates=gates,
                **extra,
            )
            results.setdefault(name, {}).update(scored)
            logging.getLogger(__name__).warning("%s %s: %s", weights, name, scored)
        for g in gated if args.disocclusion else []:
            share = pooled_disocclusion(
                model,
                open_sequence(args.kitti360),
                read_kitti_poses(args.kitti360_poses),
                args.disocclusion_seeds,
                VisibilityGate() if g else None,
            )
            column = f"{weights} + gate" if g else weights
            results.setdefault("disocclusion", {})[column] = share
            logging.getLogger(__name__).warning("%s disocclusion: %s", column, share)
    print(f"machine: {machine()}; {time.time() - started:.0f} s")
    print("command: python " + " ".join(sys.argv))
    header = " | ".join(f"{w} IoU / recall / SA / road / flagged mean, max" for w in columns)
    print(f"| sequence | {header} |")
    print("|---|" + "---|" * len(columns))
    for name, by_weights in results.items():
        if name == "disocclusion":
            print(
                "| uncovered background flagged (one car per seed, pooled, KITTI-360) | "
                + " | ".join(
                    f"{by_weights[w]['share']:.2f} % of {by_weights[w]['uncovered']}"
                    for w in columns
                )
                + " |"
            )
            continue
        cells = [
            " / ".join(cell(by_weights[w], k) for k in ("iou", "recall", "sa", "road_flagged"))
            + f" / {cell(by_weights[w], 'flagged_mean')}, {cell(by_weights[w], 'flagged_max')}"
            for w in columns
        ]
        print(f"| {name} | " + " | ".join(cells) + " |")
    if args.json is not None:
        from mambamos.files.atomic import write_json

        write_json(
            args.json,
            {"machine": machine(), "command": sys.argv, "stride": args.stride, "results": results},
        )


if __name__ == "__main__":
    main()
