"""How much of a real drive the MambaMOS weights flag as moving (no labels needed).

On ``../shared/data/kitti360_drive`` (30 real KITTI-360 scans; real movers are well under 1 % of
each scan) it reports, per weights file, the share of current-scan points whose argmax is
"moving" in: the 8-scan windows as posed by KISS-ICP odometry, the frozen window (the current
scan repeated F times: nothing can move) and the single scan (every older scan dropped)::

    python benchmarks/real_mos_check.py --weights default runs/new/last.pt [--stride 3]
"""

from __future__ import annotations

import argparse
import logging
import platform
import time
from pathlib import Path

import numpy as np

DEFAULT_DRIVE = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "kitti360_drive"


def odometry_poses(sequence, cache: Path | None) -> np.ndarray:
    """KISS-ICP poses of the drive (cached: the odometry does not change with the weights)."""
    if cache is not None and cache.exists():
        return np.load(cache)
    from staticmap.poses.pipeline import PosesConfig, estimate_poses

    result = estimate_poses(sequence, PosesConfig(detect_loops=False))
    poses = result.odometry.poses
    if cache is not None:
        np.save(cache, poses)
    return poses


def flagged_shares(
    model, scans: list, poses: np.ndarray, frames: list[int]
) -> dict[str, list[float]]:
    """Moving share of the current scan in the posed, frozen and single-scan windows."""
    from mambamos.inference.predict import predict_window
    from mambamos.labels import MOS_MOVING

    num_scans = model.config.num_scans
    shares: dict[str, list[float]] = {"window": [], "frozen": [], "single": []}
    for frame in frames:
        indices = [max(frame - i, 0) for i in range(num_scans)]
        cases = {
            "window": ([scans[i] for i in indices], [poses[i] for i in indices]),
            "frozen": ([scans[frame]] * num_scans, [poses[frame]] * num_scans),
            "single": ([scans[frame]], [poses[frame]]),
        }
        for name, (window, window_poses) in cases.items():
            probabilities = predict_window(model, window, window_poses)[0]
            shares[name].append(float(np.mean(np.argmax(probabilities, axis=1) == MOS_MOVING)))
    return shares


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--drive", type=Path, default=DEFAULT_DRIVE)
    parser.add_argument("--weights", nargs="+", default=["default"])
    parser.add_argument(
        "--stride", type=int, default=1, help="every k-th frame as the current scan"
    )
    parser.add_argument(
        "--first", type=int, default=7, help="first current frame (7: full 8-scan windows)"
    )
    parser.add_argument(
        "--poses-cache", type=Path, default=Path("/tmp/kitti360_drive_odometry.npy")
    )
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    import torch

    from mambamos.checkpoint import load_model
    from staticmap.datasets import open_sequence

    torch.set_num_threads(args.threads)
    if not (args.drive / "velodyne").is_dir():
        raise SystemExit(f"no real drive at {args.drive} (expected velodyne/*.bin)")
    sequence = open_sequence(args.drive / "velodyne")
    scans = [sequence[i] for i in range(len(sequence))]
    poses = odometry_poses(sequence, args.poses_cache)
    frames = list(range(args.first, len(scans), args.stride))
    print(
        f"# {args.drive.name}: {len(scans)} scans, current frames {frames[0]}..{frames[-1]} step {args.stride}; "
        f"{platform.processor() or platform.machine()}, {args.threads} thread(s)"
    )
    print("| weights | window % (mean) | window % (max) | frozen % | single % | s/window |")
    print("|---|---|---|---|---|---|")
    for weights in args.weights:
        model = load_model(weights)
        started = time.perf_counter()
        shares = flagged_shares(model, scans, poses, frames)
        seconds = (time.perf_counter() - started) / (3 * len(frames))
        print(
            f"| {weights} | {100 * np.mean(shares['window']):.2f} | {100 * np.max(shares['window']):.2f} | "
            f"{100 * np.mean(shares['frozen']):.2f} | {100 * np.mean(shares['single']):.2f} | {seconds:.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
