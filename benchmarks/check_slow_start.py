"""A start from standstill (issue 29 item 3): the odometry's step errors at the start of a drive.

Simulates the demo drive (``staticmap demo``: seed 42, 60 scans at 10 Hz, 0.5 s at rest, then
moving off among the town's traffic) in memory and runs the odometry on it with the slow-start
refinement on (the default) and off (kiss-icp's point-to-point result alone). Prints, for each,
the largest step error (translation of the true step against the estimated one), over the
first 20 steps and over the drive, the ATE, the odometry's seconds and the drive's fit quality.

Run:  python benchmarks/check_slow_start.py [--frames 60] [--seed 42]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import machine


class _Scans(list):
    def __init__(self, scans, poses, path):
        super().__init__(scans)
        self.poses, self.path = poses, path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--seed", type=int, default=42)
    args = parser.parse_args()
    from staticmap.poses.odometry_config import OdometryConfig
    from staticmap.poses.pipeline import PosesConfig, resolve_config, run_odometry
    from staticmap.poses.trajectory import relative_pose_errors, trajectory_error
    from staticmap.simulation import SimulationConfig, simulate

    print(f"machine: {machine()}")
    sequence = simulate(SimulationConfig(frames=args.frames, seed=args.seed))
    truth = np.asarray(sequence.poses)
    scans = _Scans(list(sequence), truth, sequence.path)
    print(
        "| start_refine | step error max, first 20 steps | step error max (scan) | "
        "ATE rmse / max | odometry s | fit rmse median / max | weakest min |"
    )
    print("|---|---|---|---|---|---|---|")
    for refine in (False, True):
        config = PosesConfig(odometry=OdometryConfig(start_refine=refine))
        odometry = resolve_config(config, scans).odometry
        start = time.perf_counter()
        run = run_odometry(scans, odometry, progress=False)
        seconds = time.perf_counter() - start
        errors = relative_pose_errors(run.poses, truth)[0]
        ate = trajectory_error(run.poses, truth)
        quality = run.registration()["quality"]
        print(
            f"| {refine} | {errors[:20].max():.3f} m | {errors.max():.3f} m "
            f"({int(errors.argmax()) + 1}) | {ate.ate_rmse:.3f} / {ate.ate_max:.3f} m | "
            f"{seconds:.1f} | {quality.get('rmse_median')} / {quality.get('rmse_max')} m | "
            f"{quality.get('weakest_min')} |"
        )


if __name__ == "__main__":
    main()
