"""Speed of the poses chain on simulated 64-beam scans.

1. Odometry frames per second: staticmap's ``Odometry.register`` (range mask, deskew
   guard, bad-input checks) against kiss-icp's own ``KissICP.register_frame`` on the same
   in-memory scans (per-point times from the azimuth, so both deskew), same config, same
   process, interleaved runs, best of ``--repeats``.
2. Loop detection (local maps, map_closures queries, ICP/overlap verification) and the
   GTSAM graph solve for ``--loop-frames`` scans, fed with ground-truth poses plus an
   injected yaw drift (so the graph has work to do).

Run:  python benchmarks/bench_odometry.py [--frames 150] [--loop-frames 1000]
Prints a markdown table with the machine and the command.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

# Benchmark the checkout this script lives in, not whichever staticmap is installed.
from _common import machine  # noqa: E402


def _simulate(frames: int):
    from staticmap.simulation import SimulationConfig, simulate

    sequence = simulate(SimulationConfig(frames=frames, seed=0))  # 64 beams by default
    scans = [sequence[i] for i in range(frames)]
    for scan in scans:  # per-point times from the azimuth of a spinning sensor: deskew on
        azimuth = np.arctan2(scan.points[:, 1], scan.points[:, 0])
        scan.times = (azimuth + np.pi) / (2 * np.pi) * 0.1
    return sequence, scans


def bench_odometry(scans, config, repeats: int) -> tuple[float, float]:
    from kiss_icp.kiss_icp import KissICP

    from staticmap.poses.odometry import Odometry
    from staticmap.poses.odometry_config import kiss_config

    ours, theirs = [], []
    raw = [(scan.points.astype(np.float64), scan.times) for scan in scans]

    def run_ours() -> None:
        odometry = Odometry(config)
        start = time.perf_counter()
        for scan in scans:
            odometry.register(scan)
        ours.append(time.perf_counter() - start)

    def run_theirs() -> None:
        kiss = KissICP(kiss_config(config))
        start = time.perf_counter()
        for points, times in raw:
            kiss.register_frame(points, times)
        theirs.append(time.perf_counter() - start)

    for repeat in range(repeats):  # alternate who goes first
        for run in (run_ours, run_theirs) if repeat % 2 == 0 else (run_theirs, run_ours):
            run()
    return len(scans) / min(ours), len(scans) / min(theirs)


def bench_loops(sequence, scans, config) -> dict:
    from scipy.spatial.transform import Rotation

    from staticmap.poses.graph import optimize_pose_graph
    from staticmap.poses.loops.detector import LoopClosureConfig, LoopDetector
    from staticmap.poses.odometry import range_mask
    from staticmap.poses.trajectory import trajectory_error

    drift = np.eye(4)
    drift[:3, :3] = Rotation.from_euler("z", 0.05, degrees=True).as_matrix()
    gt = sequence.poses
    poses = [np.linalg.inv(gt[0]) @ gt[0]]
    for i in range(1, len(gt)):
        poses.append(poses[-1] @ drift @ np.linalg.inv(gt[i - 1]) @ gt[i])
    poses = np.stack(poses)
    detector = LoopDetector(LoopClosureConfig(), config.max_range)
    start = time.perf_counter()
    for i, scan in enumerate(scans):
        detector.add(
            i, scan.points[range_mask(scan.points, config.min_range, config.max_range)], poses[i]
        )
    closures = detector.finish()
    loops = time.perf_counter() - start
    start = time.perf_counter()
    result = optimize_pose_graph(poses, closures)
    graph = time.perf_counter() - start
    before = trajectory_error(poses, gt).ate_rmse
    after = trajectory_error(result.poses, gt).ate_rmse
    return {
        "scans": len(scans),
        "local_maps": len(detector.local_maps),
        "candidates": detector.candidates,
        "closures": len(result.accepted),
        "loops_s": loops,
        "graph_s": graph,
        "ate_before": before,
        "ate_after": after,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150, help="scans for the odometry timing")
    parser.add_argument("--loop-frames", type=int, default=1000, help="scans for loops + graph")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()

    import logging

    logging.basicConfig(level=logging.WARNING)
    from staticmap.poses.odometry_config import OdometryConfig, derive_config

    sequence, scans = _simulate(args.frames)
    config = derive_config(OdometryConfig(), scans[:: max(1, len(scans) // 5)])
    ours, theirs = bench_odometry(scans, config, args.repeats)
    points = np.mean([len(s) for s in scans])
    loop_sequence, loop_scans = (
        (sequence, scans) if args.loop_frames == args.frames else _simulate(args.loop_frames)
    )
    loops = bench_loops(loop_sequence, loop_scans, config)

    print(f"machine: {machine()}")
    print(f"command: python {' '.join(sys.argv)}")
    print(
        f"scans: simulated 64-beam, {points:.0f} points each, max_range {config.max_range} m, "
        f"voxel {config.voxel_size} m\n"
    )
    print("| stage | measure | value |")
    print("|---|---|---|")
    print(
        f"| odometry, staticmap `Odometry.register` | frames/s ({args.frames} scans, best of {args.repeats}) | {ours:.1f} |"
    )
    print(
        f"| odometry, kiss-icp `KissICP.register_frame` | frames/s (same scans, same run) | {theirs:.1f} |"
    )
    print(f"| odometry overhead over kiss-icp | % | {100 * (theirs / ours - 1):+.1f} |")
    print(
        f"| loop detection ({loops['scans']} scans, {loops['local_maps']} local maps) | s total | {loops['loops_s']:.1f} |"
    )
    print(
        f"| loop candidates / verified closures used | count | {loops['candidates']} / {loops['closures']} |"
    )
    print(f"| pose-graph solve ({loops['scans']} poses) | s | {loops['graph_s']:.2f} |")
    print(
        f"| ATE with 0.05 deg/scan yaw drift: before / after | m | {loops['ate_before']:.2f} / {loops['ate_after']:.2f} |"
    )


if __name__ == "__main__":
    main()
