"""Seconds per scan of the integrator's free-space pass and of DUFOMap (1 thread), same scans.

Run: python benchmarks/bench_free_space.py [--frames 60] [--beams 64] [--columns 1024]
     [--seed 31] [--cache /tmp/staticmap_free_space_scans.npz] [--skip-dufomap]
The drive is simulated once (ground-truth poses, world-frame points) and cached in ``--cache``
so that repeated runs and check_free_space.py time the same scans. Ours: every scan inserted
into a VoxelMapIntegrator (default settings), then ``integrate_free_space()`` timed. DUFOMap:
``run`` per scan, ``oncePropagateCluster``, ``segment`` of all points, timed together (that is
its whole removal). Prints a Markdown table with the machine, the command and the load average.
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

from mambamos.labels import is_moving
from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.simulation import SimulationConfig, simulate


def load_scans(cache: Path, frames: int, beams: int, columns: int, seed: int) -> dict:
    """World points, poses and moving flags of a simulated drive, simulated once per setting."""
    settings = np.array([frames, beams, columns, seed])
    if cache.exists():
        with np.load(cache) as data:
            if (data["settings"] == settings).all():
                return {name: data[name] for name in data.files}
    config = SimulationConfig(frames=frames, seed=seed, standstill=0.0)
    config.sensor.beams, config.sensor.columns = beams, columns
    sequence = simulate(config)
    points, moving, sizes = [], [], []
    for scan in sequence:
        pose = sequence.poses[scan.index]
        points.append(scan.world_points(pose).astype(np.float32))
        moving.append(is_moving(scan.labels))
        sizes.append(len(points[-1]))
    scans = {
        "settings": settings,
        "points": np.concatenate(points),
        "moving": np.concatenate(moving),
        "sizes": np.asarray(sizes),
        "poses": np.asarray(sequence.poses),
    }
    cache.parent.mkdir(parents=True, exist_ok=True)
    np.savez(cache, **scans)
    return scans


def split(scans: dict) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(world points, 4x4 pose, moving) per scan."""
    parts = np.split(np.arange(len(scans["points"])), np.cumsum(scans["sizes"])[:-1])
    return [
        (scans["points"][p], scans["poses"][k], scans["moving"][p]) for k, p in enumerate(parts)
    ]


def filled_integrator(
    scans: dict, work_dir: Path, config: IntegratorConfig | None = None
) -> VoxelMapIntegrator:
    integrator = VoxelMapIntegrator(config or IntegratorConfig(), work_dir)
    for k, (points, pose, moving) in enumerate(split(scans)):
        integrator.add_scan(
            k, points, pose[:3, 3], np.zeros(len(points), np.float32), moving_gt=moving
        )
    return integrator


def time_ours(scans: dict) -> float:
    with tempfile.TemporaryDirectory() as work:
        integrator = filled_integrator(scans, Path(work))
        start = time.perf_counter()
        integrator.integrate_free_space()
        return time.perf_counter() - start


def time_dufomap(scans: dict) -> float:
    from dufomap import dufomap

    parts = split(scans)
    start = time.perf_counter()
    mapper = dufomap(0.1, 0.2, 1, num_threads=1)
    for points, pose, _ in parts:
        mapper.run(points.astype(np.float64), pose, cloud_transform=False)
    mapper.oncePropagateCluster(if_propagate=True, if_cluster=False)
    mapper.segment(scans["points"].astype(np.float64), np.eye(4), cloud_transform=False)
    return time.perf_counter() - start


def add_scan_arguments(parser: argparse.ArgumentParser) -> None:
    """The options that pick the simulated drive (and its cache), shared with check_free_space."""
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--beams", type=int, default=64)
    parser.add_argument("--columns", type=int, default=1024)
    parser.add_argument("--seed", type=int, default=31)
    parser.add_argument(
        "--cache", type=Path, default=Path(tempfile.gettempdir()) / "staticmap_free_space_scans.npz"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_scan_arguments(parser)
    parser.add_argument("--skip-dufomap", action="store_true")
    args = parser.parse_args()

    scans = load_scans(args.cache, args.frames, args.beams, args.columns, args.seed)
    frames = len(scans["sizes"])
    load_before = os.getloadavg()
    ours = time_ours(scans) / frames
    theirs = float("nan") if args.skip_dufomap else time_dufomap(scans) / frames
    load_after = os.getloadavg()

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}, numpy {np.__version__}"
    )
    print("command: python " + " ".join(sys.argv))
    print(
        f"load average (1 min) before / after: {load_before[0]:.2f} / {load_after[0]:.2f} "
        "(a shared machine: the timings move with it)"
    )
    print()
    print(
        "| scans | points per scan | ours free-space s/scan | DUFOMap s/scan (1 thread) | ratio |"
    )
    print("|---|---|---|---|---|")
    ratio = "-" if args.skip_dufomap else f"{ours / theirs:.2f}x"
    print(f"| {frames} | {int(np.mean(scans['sizes'])):,} | {ours:.3f} | {theirs:.3f} | {ratio} |")


if __name__ == "__main__":
    main()
