"""Self-adaptation, measured: pseudo-label precision/recall, moving IoU before/after, a real drive.

For every simulated sequence (labelled; the labels are used only to score): the pseudo-labels'
precision and recall of moving and static points against the ground truth, the moving IoU of the
starting and the adapted weights (``mos_eval_strided.py``'s protocol: every ``--stride``-th frame,
as the model card), the held-out check's verdict and the time. On the real KITTI-360 drive (no
labels): the flagged share per scan (``real_mos_check.py``'s windows) and the points a
``staticmap build`` keeps, before/after::

    nice -n 5 python benchmarks/adapt_eval.py --steps 120 data/sim/eval_900 data/sim/eval_901 data/sim/eval_903
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
from real_mos_check import DEFAULT_DRIVE, flagged_shares, odometry_poses


def pseudo_label_scores(sequence, labels) -> dict:
    """Precision and recall (%) of the moving and static pseudo-labels against ground truth."""
    from mambamos.labels import mos_classes

    truth = np.concatenate([mos_classes(sequence[k].labels) for k in range(len(sequence))])
    guess = np.concatenate(labels.targets)
    out = {}
    for name, guessed, true in (
        ("moving", guess == 3, truth == 3),
        ("static", guess == 1, (truth == 1) | (truth == 2)),
    ):
        hit = int((guessed & true).sum())
        out[name] = (
            100.0 * hit / max(int(guessed.sum()), 1),
            100.0 * hit / max(int(true.sum()), 1),
        )
    return out


def strided_iou(weights, sequence, stride: int) -> float:
    from mambamos.checkpoint import load_model
    from mambamos.inference.evaluate import MOSEvaluator
    from mambamos.inference.predict import predict_window
    from mambamos.training.dataset import read_window

    model = load_model(weights)
    evaluator = MOSEvaluator()
    for frame in range(0, len(sequence), stride):
        scans = read_window(sequence, frame, model.config.num_scans)
        probabilities = predict_window(model, scans)[0]
        evaluator.add_labels(np.argmax(probabilities, axis=1), scans[0].labels, scans[0].points)
    return 100.0 * evaluator.result()["moving"]["iou"]


def simulated_row(path: str, config, stride: int, work: Path) -> str:
    from staticmap.adapt import pseudo_labels
    from staticmap.adapt.run import adapt_sequence
    from staticmap.datasets import open_sequence

    sequence = open_sequence(path)
    started = time.monotonic()
    labels = pseudo_labels(sequence, sequence.poses, config=config.pseudo, progress=False)
    label_seconds = time.monotonic() - started
    scores = pseudo_label_scores(sequence, labels)
    result = adapt_sequence(
        sequence,
        sequence.poses,
        sequence.poses,
        work / f"{Path(path).name}.pt",
        config,
        progress=False,
        labels=labels,
    )
    seconds = label_seconds + result.summary["seconds"]
    before = strided_iou(config.init, sequence, stride)
    after = strided_iou(result.weights, sequence, stride) if result.adopted else before
    tuned = _tuned_iou(result, sequence, stride, work) if not result.adopted else after
    check = result.summary.get("check_before") or {}, result.summary.get("check_after") or {}
    return (
        f"| {Path(path).name} | {scores['moving'][0]:.2f} / {scores['moving'][1]:.2f} | "
        f"{scores['static'][0]:.2f} / {scores['static'][1]:.2f} | "
        f"{labels.counts['moving']:,} / {labels.counts['static']:,} / {labels.counts['ignored']:,} | "
        f"{before:.2f} | {tuned:.2f} | {_score(check[0])} -> {_score(check[1])} | "
        f"{'adapted' if result.adopted else 'default kept'} | {after:.2f} | "
        f"{result.summary['steps']} | {seconds:.0f} |"
    )


def _tuned_iou(result, sequence, stride: int, work: Path) -> float:
    """The fine-tuned weights' IoU where the check kept the default (what the check prevented)."""
    from mambamos.checkpoint import load_model, save_checkpoint

    if result.tuned_state is None:
        return float("nan")
    model = load_model(result.weights)
    model.load_state_dict(result.tuned_state)
    save_checkpoint(model, work / "rejected.pt")
    return strided_iou(work / "rejected.pt", sequence, stride)


def _score(check: dict) -> str:
    return f"{check['score']:.2f}" if check else "-"


def real_rows(drive: Path, config, work: Path, poses_cache: Path) -> list[str]:
    from mambamos.checkpoint import load_model
    from staticmap.adapt.run import adapt_sequence
    from staticmap.datasets import open_sequence
    from staticmap.integrator import IntegratorConfig
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig

    sequence = open_sequence(drive / "velodyne")
    poses = odometry_poses(sequence, poses_cache)
    integrator = IntegratorConfig().for_pose_source("odometry")
    result = adapt_sequence(
        sequence, poses, poses, work / "kitti360.pt", config, integrator, progress=False
    )
    scans = [sequence[i] for i in range(len(sequence))]
    rows = []
    for name, weights in (
        ("default", config.init),
        ("adapted" if result.adopted else "default kept", result.weights),
    ):
        shares = flagged_shares(load_model(weights), scans, poses, list(range(7, len(scans))))[
            "window"
        ]
        built = BuildConfig.model_validate(
            {"labeler": {"weights": str(weights)}, "output": {"picture": False}}
        )
        report = build_static_map(
            sequence, built, work / f"build_{name.replace(' ', '_')}", progress=False
        )
        rows.append(
            f"| {drive.name} | {name} | {100 * np.mean(shares):.2f} | {100 * np.max(shares):.2f} | "
            f"{report['static_points']:,} of {report['raw_points']:,} "
            f"({100 * report['static_points'] / report['raw_points']:.2f} %) | "
            f"{result.summary['steps']} | {result.summary['seconds']:.0f} |"
        )
    rows.append(
        f"(check: {result.summary['reason']}; pseudo-labels {result.summary['pseudo_labels']})"
    )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("sequences", nargs="*")
    parser.add_argument(
        "--steps", type=int, default=None, help="fine-tune steps (default: AdaptConfig's)"
    )
    parser.add_argument(
        "--lr", type=float, default=None, help="peak learning rate (default: AdaptConfig's)"
    )
    parser.add_argument("--stride", type=int, default=2)
    parser.add_argument(
        "--drive", type=Path, default=DEFAULT_DRIVE, help="real drive (velodyne/*.bin)"
    )
    parser.add_argument(
        "--poses-cache", type=Path, default=Path("/tmp/kitti360_drive_odometry.npy")
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    from staticmap.adapt import AdaptConfig

    chosen = {"steps": args.steps, "lr": args.lr}
    config = AdaptConfig(**{key: value for key, value in chosen.items() if value is not None})
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
        f"{os.getloadavg()[0]:.1f}; steps {config.steps}, lr {config.lr:g}, stride {args.stride}",
        flush=True,
    )
    with tempfile.TemporaryDirectory(prefix="adapt-eval-") as folder:
        work = Path(folder)
        if args.sequences:
            print(
                "| sequence | moving P / R % | static P / R % | pseudo moving / static / ignored | "
                "IoU default | IoU tuned | held-out check | verdict | IoU after | steps | s |"
            )
            print("|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
        for path in args.sequences:
            print(simulated_row(path, config, args.stride, work), flush=True)
        if (args.drive / "velodyne").is_dir():
            print("| drive | weights | flagged % mean | max | build keeps | steps | s |")
            print("|---|---|---|---|---|---|---|", flush=True)
            for row in real_rows(args.drive, config, work, args.poses_cache):
                print(row, flush=True)
        print(f"# load at the end {os.getloadavg()[0]:.1f}", flush=True)


if __name__ == "__main__":
    main()
