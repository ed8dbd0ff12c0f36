"""Soak: memory and work-folder size of ``build`` along a long drive around the same blocks.

Run: python benchmarks/soak_build.py [--frames 2000] [--beams 32] [--columns 512] [--every 100]
     [--labeler none] [--poses ground-truth] [--max-points-per-voxel N] [--cap-cells N]
The simulated drive circles one block (about 350 scans a lap at 8 m/s), so the mapped area
is covered after the first lap and memory should stop growing. Every ``--every`` scans read,
the table gets the resident memory now, the peak so far (ru_maxrss) and the size of the
build's work folder on disk; the last rows are the end of the integrate, free-space and write
stages. Prints a Markdown table with the machine, the command, the load average and the growth
per scan over the second half of the drive.

Where the voxels grow: the benchmark wraps ``VoxelMapIntegrator.add_scan`` (instrumentation
only) to count, per row, the voxels the map has, the voxels its last ``--every`` scans created,
the share of those next to a voxel that existed before the scan (a mapped surface growing at
its edge or thickening: range noise) and the share created by returns beyond 40 m (sparse far
ground and walls filling in: the real area within the sensor's range).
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
from _common import resident_mb

from staticmap.integrator import VoxelMapIntegrator
from staticmap.integrator.keys import neighbour_offsets, voxel_keys
from staticmap.pipeline import pipeline
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.report import peak_memory_mb
from staticmap.simulation import SimulationConfig, simulate


def folder_mb(out: Path) -> float:
    """Bytes under the build's work folder(s) beside ``out``."""
    total = 0
    for work in out.parent.glob(f".{out.name}.work-*"):
        total += sum(p.stat().st_size for p in work.rglob("*") if p.is_file())
    return total / 2**20


class VoxelGrowth:
    """Counts new voxels per scan: next to existing ones, and from returns beyond 40 m."""

    FAR = 40.0

    def __init__(self):
        self.voxels = self.new = self.adjacent = self.far = 0
        self._offsets = neighbour_offsets(1, include_centre=False)
        original = VoxelMapIntegrator.add_scan

        def counting(integrator, index, world_points, origin, *args, **kwargs):
            before = len(integrator.index)
            original(integrator, index, world_points, origin, *args, **kwargs)
            self.record(integrator, before, world_points, origin)

        VoxelMapIntegrator.add_scan = counting

    def record(self, integrator, before: int, points, origin) -> None:
        self.voxels = len(integrator.index)
        if self.voxels == before or before == 0:
            return
        # ids in insertion order: the new ones are before..voxels (keys by id, in pages)
        new = integrator.voxel_keys.gather(np.arange(before, self.voxels))
        around = integrator.index.lookup((new[:, None] + self._offsets).ravel())
        existed = ((around >= 0) & (around < before)).reshape(len(new), -1)
        self.new += len(new)
        self.adjacent += int(existed.any(axis=1).sum())
        ids = integrator.index.lookup(voxel_keys(points, integrator.config.voxel_size))
        fresh = np.flatnonzero(ids >= before)
        _, first = np.unique(ids[fresh], return_index=True)  # one return per new voxel
        ranges = np.linalg.norm(np.asarray(points)[fresh[first]] - np.asarray(origin), axis=1)
        self.far += int((ranges > self.FAR).sum())

    def take(self) -> tuple[int, int, float, float]:
        """(voxels, new since the last take, share adjacent, share far); resets the counts."""
        row = (self.voxels, self.new, self.adjacent / max(self.new, 1), self.far / max(self.new, 1))
        self.new = self.adjacent = self.far = 0
        return row


class Sampled:
    """The sequence; reading scan k (k a multiple of ``every``) samples memory and disk."""

    def __init__(self, sequence, out: Path, every: int, growth: VoxelGrowth):
        self.sequence, self.out, self.every, self.growth = sequence, out, every, growth
        self.format, self.path, self.poses = sequence.format, sequence.path, sequence.poses
        self.has_labels = sequence.has_labels
        self.rows: list[tuple] = []
        self.start = time.perf_counter()

    def sample(self, label) -> None:
        self.rows.append(
            (
                label,
                resident_mb(),
                peak_memory_mb(),
                folder_mb(self.out),
                time.perf_counter() - self.start,
                *self.growth.take(),
            )
        )

    def after(self, owner, name: str, label: str) -> None:
        """Sample once ``owner.name`` (a stage's function) returns."""
        original = getattr(owner, name)

        def sampled(*args, **kwargs):
            value = original(*args, **kwargs)
            self.sample(label)
            return value

        setattr(owner, name, sampled)

    def __len__(self) -> int:
        return len(self.sequence)

    def __getitem__(self, k: int):
        if k and k % self.every == 0:
            self.sample(k)
        return self.sequence[k]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--beams", type=int, default=32)
    parser.add_argument("--columns", type=int, default=512)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--every", type=int, default=100)
    parser.add_argument("--labeler", default="none")
    parser.add_argument("--poses", default="ground-truth")
    parser.add_argument(
        "--max-points-per-voxel",
        type=int,
        default=None,
        help="integrator.max_points_per_voxel (default: the config's)",
    )
    parser.add_argument(
        "--cap-cells", type=int, default=None, help="integrator.cap_cells (default: the config's)"
    )
    args = parser.parse_args()
    config = SimulationConfig(frames=args.frames, seed=args.seed, standstill=0.0)
    config.sensor.beams, config.sensor.columns = args.beams, args.columns
    integrator = {
        name: value
        for name, value in (
            ("max_points_per_voxel", args.max_points_per_voxel),
            ("cap_cells", args.cap_cells),
        )
        if value is not None
    }
    settings = BuildConfig.model_validate(
        {
            "labeler": {"name": args.labeler},
            "poses": {"source": args.poses},
            "integrator": integrator,
            "output": {"picture": False},
        }
    )
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "map"
        drive = Sampled(simulate(config), out, args.every, VoxelGrowth())
        drive.after(VoxelMapIntegrator, "integrate_free_space", "end of free space")
        drive.after(pipeline, "score_streamed", "end of metrics")
        report = build_static_map(drive, settings, out, progress=False)
        drive.sample("end of build")
        output_mb = sum(p.stat().st_size for p in out.rglob("*") if p.is_file()) / 2**20
    print(
        f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    print("command: python " + " ".join(sys.argv))
    print(
        f"max_points_per_voxel {settings.integrator.max_points_per_voxel}, cap_cells "
        f"{settings.integrator.cap_cells}, "
        f"raw map points {report['raw_points']:,}, voxels {report['voxels']:,}, "
        f"outputs {output_mb:.0f} MB, stage seconds {report['seconds']}"
    )
    print()
    print(
        "| scans read | RSS now [MB] | peak RSS [MB] | work folder [MB] | elapsed [s] "
        "| voxels | new voxels | next to old | beyond 40 m |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for label, now, peak, disk, elapsed, voxels, new, adjacent, far in drive.rows:
        print(
            f"| {label} | {now:,.0f} | {peak:,.0f} | {disk:,.1f} | {elapsed:,.0f} | "
            f"{voxels:,} | {new:,} | {100 * adjacent:.0f} % | {100 * far:.0f} % |"
        )
    half = [r for r in drive.rows if isinstance(r[0], int) and r[0] >= args.frames // 2]
    if len(half) >= 2:
        (k0, _, p0, d0, *_), (k1, _, p1, d1, *_) = half[0], half[-1]
        print(
            f"\nsecond half: peak RSS {(p1 - p0) / (k1 - k0):+.3f} MB/scan, work folder "
            f"{(d1 - d0) / (k1 - k0):+.3f} MB/scan"
        )


if __name__ == "__main__":
    main()
