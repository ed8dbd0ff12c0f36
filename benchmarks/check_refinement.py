"""The scan-to-map refinement (issue 29 item 2): trajectory error of the poses chain before and
after it, on sequences with ground-truth poses.

Runs ``estimate_poses`` once per sequence with the refinement on (the default): the pose graph's
poses (``graph_poses``) are the chain without it, ``poses`` with it. Prints ATE rmse / max (evo's
definitions, ``staticmap.poses.trajectory``), the RPE over one step, the refinement's median
point-to-plane residual before and after, and its seconds.

Run:  python benchmarks/check_refinement.py SEQ [SEQ ...] [--rounds N] [--neighbours K]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from _common import machine


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sequences", nargs="+", help="sequence folders with ground-truth poses")
    parser.add_argument("--rounds", type=int, help="refinement rounds (default: the config's)")
    parser.add_argument("--neighbours", type=int, help="scans on each side (default: the config's)")
    args = parser.parse_args()
    from staticmap.datasets import open_sequence
    from staticmap.poses.pipeline import PosesConfig, estimate_poses
    from staticmap.poses.trajectory import trajectory_error

    print(f"machine: {machine()}")
    print(f"command: python benchmarks/check_refinement.py {' '.join(sys.argv[1:])}")
    config = PosesConfig()
    if args.rounds:
        config.refine.rounds = args.rounds
    if args.neighbours:
        config.refine.neighbours = args.neighbours
    print(
        "| sequence | scans | ATE rmse / max, cm, without | with | RPE, cm, without / with "
        "| residual before / after, cm | refinement s | odometry s |"
    )
    print("|---|---:|---|---|---|---|---:|---:|")
    for path in args.sequences:
        sequence = open_sequence(path)
        if sequence.poses is None:
            print(f"| {path} | no ground-truth poses: skipped |")
            continue
        result = estimate_poses(sequence, config, progress=False)
        truth = np.asarray(sequence.poses)
        before = trajectory_error(result.graph_poses, truth)
        after = trajectory_error(result.poses, truth)
        report = result.refinement or {}
        print(
            f"| {path} | {len(truth)} | {before.ate_rmse * 100:.2f} / {before.ate_max * 100:.2f} "
            f"| {after.ate_rmse * 100:.2f} / {after.ate_max * 100:.2f} "
            f"| {before.rpe_translation_rmse * 100:.2f} / {after.rpe_translation_rmse * 100:.2f} "
            f"| {report.get('residual_before_cm')} / {report.get('residual_after_cm')} "
            f"| {report.get('seconds')} | {result.seconds['odometry']:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
