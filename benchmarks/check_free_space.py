"""Check that the free-space pass gives exactly the results of the pre-speed-up implementation.

Run: python benchmarks/check_free_space.py [--variant-scans 12] (plus bench_free_space.py's
     --frames/--beams/--columns/--seed/--cache to pick the simulated drive)
The reference below is the implementation before the block filter (every ray sample looked
up by binary search in the sorted tracked keys), kept here only. Both count, on the same
scans, the scans that saw each tracked voxel free, and flag the void voxels; the per-voxel
counts and the flags must be identical. Default settings on the whole drive, then settings
variants (d_p, d_s, ray step and stride, tiny chunks) on its first ``--variant-scans`` scans.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_free_space import add_scan_arguments, filled_integrator, load_scans  # noqa: E402

from staticmap.integrator import IntegratorConfig
from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.keys import neighbour_offsets, pack_axes
from staticmap.integrator.voxels import lookup_sorted


def reference_dilate(keys, radius, block=200_000):
    """The former freespace.dilate: all (2r+1)^3 offsets at once, in blocks of keys."""
    keys = np.unique(keys)
    if radius == 0:
        return keys
    offsets = neighbour_offsets(radius)
    parts = [
        np.unique((keys[i : i + block, None] + offsets).ravel()) for i in range(0, len(keys), block)
    ]
    return np.unique(np.concatenate(parts)) if parts else keys


def reference_keys(origin, points, config):
    """The former rays.free_space_keys: keys of every free-space sample, in chunks."""
    voxel = config.voxel_size
    origin = np.asarray(origin, dtype=np.float64).reshape(3)
    rays = (np.asarray(points, dtype=np.float64)[:: config.ray_stride] - origin) / voxel
    ranges = np.linalg.norm(rays, axis=1)
    lengths = np.minimum(ranges - config.sensor_noise / voxel, config.free_space_range / voxel)
    step = config.ray_step
    usable = lengths > step
    directions = (rays[usable] / ranges[usable, None]).astype(np.float32)
    counts = np.floor(lengths[usable] / step).astype(np.int64)
    ends = np.cumsum(counts)
    origin_voxels = (origin / voxel).astype(np.float32)
    start = 0
    while start < len(counts):
        base = ends[start - 1] if start else 0
        stop = max(start + 1, int(np.searchsorted(ends, base + config.chunk_samples, "right")))
        chunk = counts[start:stop]
        ray = np.repeat(np.arange(start, stop, dtype=np.int32), chunk)
        first = np.repeat((np.cumsum(chunk) - chunk).astype(np.float32), chunk)
        t = (np.arange(len(ray), dtype=np.float32) - first + np.float32(0.5)) * np.float32(step)
        axes = [
            np.floor(origin_voxels[a] + directions[ray, a] * t).astype(np.int64) for a in range(3)
        ]
        yield pack_axes(*axes)
        start = stop


class ReferenceFreeSpace(FreeSpace):
    """FreeSpace with the former dilation, add_scan and void (every offset counted)."""

    def __init__(self, occupied_keys, config):
        self.config = config
        self.occupied = occupied_keys
        self.tracked = reference_dilate(occupied_keys, config.pose_error)
        self.free_scans = np.zeros(len(self.tracked), np.int32)

    def add_scan(self, origin, points, hit_keys):
        seen = []
        for keys in reference_keys(origin, points, self.config):
            positions = lookup_sorted(self.tracked, keys)
            seen.append(np.unique(positions[positions >= 0]))
        if not seen:
            return
        seen = np.unique(np.concatenate(seen))
        hits = reference_dilate(hit_keys, self.config.pose_error)
        seen = seen[lookup_sorted(hits, self.tracked[seen]) < 0]
        self.free_scans[seen] += 1

    def void(self):
        own = self.free_scans[lookup_sorted(self.tracked, self.occupied)]
        void = own >= self.config.min_free_scans
        if self.config.pose_error:
            candidates = np.flatnonzero(void)
            offsets = neighbour_offsets(self.config.pose_error, include_centre=False)
            seen = np.zeros(len(candidates), np.int32)
            for offset in offsets:
                around = lookup_sorted(self.tracked, self.occupied[candidates] + offset)
                seen += self.free_scans[around] > 0
            void[candidates] = seen >= self.config.free_neighbours * len(offsets)
        return void


def compare(scans: dict, config: IntegratorConfig, limit: int | None) -> bool:
    with tempfile.TemporaryDirectory() as work:
        integrator = filled_integrator(scans, Path(work), config)
        keys = integrator.index.keys_by_id()
        spaces, seconds = [ReferenceFreeSpace(keys, config), FreeSpace(keys, config)], [0.0, 0.0]
        scans_cast = 0
        for _index, data in integrator.scan_data():
            if limit is not None and scans_cast >= limit:
                break
            scans_cast += 1
            for s, space in enumerate(spaces):
                start = time.perf_counter()
                space.add_scan(data["origin"], data["points"], keys[data["voxel"]])
                seconds[s] += time.perf_counter() - start
    old, new = spaces
    same = (old.tracked == new.tracked).all() and (old.free_scans == new.free_scans).all()
    old_void, new_void = old.void(), new.void()
    same = bool(same and (old_void == new_void).all())
    changed = config.model_dump(exclude_defaults=True)
    print(
        f"| {changed or 'defaults'} | {scans_cast} | {int((new.free_scans > 0).sum()):,} "
        f"| {int(new_void.sum()):,} | {seconds[0]:.1f} | {seconds[1]:.1f} | "
        f"{'identical' if same else 'DIFFERENT'} |",
        flush=True,
    )
    return same


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_scan_arguments(parser)
    parser.add_argument("--variant-scans", type=int, default=12)
    args = parser.parse_args()
    scans = load_scans(args.cache, args.frames, args.beams, args.columns, args.seed)
    variants = [
        {"pose_error": 0},
        {"pose_error": 2},
        {"sensor_noise": 0.0},
        {"ray_step": 0.5},
        {"ray_step": 0.7, "ray_stride": 3},
        {"chunk_samples": 10_000},
        {"voxel_size": 0.2, "free_space_range": 30.0},
        {"free_neighbours": 0.8},
        {"pose_error": 2, "free_neighbours": 0.9},
    ]
    print(
        "| settings | scans | voxels seen free | void voxels | reference s | new s "
        "| counts and void |"
    )
    print("|---|---|---|---|---|---|---|")
    ok = compare(scans, IntegratorConfig(), None)
    for variant in variants:
        ok &= compare(scans, IntegratorConfig(**variant), args.variant_scans)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
