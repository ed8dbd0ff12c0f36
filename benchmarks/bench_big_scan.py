"""Peak memory and time of ``build`` on a drive holding one very dense scan (issue 15).

Run: python benchmarks/bench_big_scan.py [--points 5000000] [--frames 3]
Frame 1 of a short drive has ``--points`` returns (a ground disc and building walls within
50 m, the scene a dense sensor sees); the other frames have 30,000. The build (labeler none,
ground-truth poses, no picture) runs in this process; peak RSS is ru_maxrss. Prints a
Markdown table with the machine, the command and the load average.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.report import peak_memory_mb
from staticmap.scan import Scan


def dense_scan(points: int, index: int, seed: int) -> Scan:
    """A ground disc (60 %) and four building walls (40 %) around the sensor, sensor frame."""
    rng = np.random.default_rng(seed + index)
    ground = int(points * 0.6)
    radius, angle = 50 * np.sqrt(rng.uniform(0.0016, 1, ground)), rng.uniform(0, 2 * np.pi, ground)
    floor = np.column_stack([radius * np.cos(angle), radius * np.sin(angle), np.full(ground, -1.7)])
    walls = points - ground
    side = rng.integers(0, 4, walls)
    along, height = rng.uniform(-30, 30, walls), rng.uniform(-1.7, 10, walls)
    offset = np.where(side % 2 == 0, 20.0, -20.0)
    x = np.where(side < 2, offset, along)
    y = np.where(side < 2, along, offset)
    xyz = np.column_stack([x, y, height])
    return Scan(
        points=np.concatenate([floor, xyz]).astype(np.float32),
        index=index,
        timestamp=0.1 * index,
        intensity=np.full(points, 0.5, np.float32),
    )


class DenseDrive:
    """A drive along x at 1 m per frame; frame 1 is the dense one."""

    format, has_labels = "bench", False

    def __init__(self, dense_points: int, frames: int, seed: int = 0):
        self.path = Path("dense-drive")
        self.sizes = [dense_points if k == 1 else 30_000 for k in range(frames)]
        self.poses = np.tile(np.eye(4), (frames, 1, 1))
        self.poses[:, 0, 3] = np.arange(frames, dtype=float)
        self.seed = seed

    def __len__(self) -> int:
        return len(self.sizes)

    def __getitem__(self, k: int) -> Scan:
        scan = dense_scan(self.sizes[k], k, self.seed)
        scan.pose = self.poses[k]
        return scan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=5_000_000)
    parser.add_argument("--frames", type=int, default=3)
    args = parser.parse_args()
    settings = BuildConfig.model_validate(
        {
            "labeler": {"name": "none"},
            "poses": {"source": "ground-truth"},
            "output": {"picture": False},
        }
    )
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        report = build_static_map(
            DenseDrive(args.points, args.frames), settings, Path(folder) / "map", progress=False
        )
    seconds = time.perf_counter() - start
    print(
        f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    print("command: python " + " ".join(sys.argv))
    print()
    print(
        "| dense scan points | frames | raw map points | free space [s] | total [s] "
        "| peak RSS [MB] |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    print(
        f"| {args.points:,} | {args.frames} | {report['raw_points']:,} | "
        f"{report['seconds'].get('free space', 0):.1f} | {seconds:.1f} | "
        f"{peak_memory_mb():,.0f} |"
    )


if __name__ == "__main__":
    main()
