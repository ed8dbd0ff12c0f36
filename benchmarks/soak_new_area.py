"""Soak: memory of the integrator along a long 64-beam drive through new area.

Run: python benchmarks/soak_new_area.py [--replays 30] [--every 30] [--shift 400]
     [--drive PATH] [--poses-cache /tmp/kitti360_drive_odometry.npy] [--tile-voxels N]
     [--labelled]
The 30 real KITTI-360 scans (HDL-64E, about 120k points a scan) are replayed ``--replays``
times, replay r shifted by r x ``--shift`` metres in x (more than twice the sensor's range, so
every replay maps new ground and no ray of one replay reaches another's voxels), with their
KISS-ICP poses (computed once and cached). The integrator is driven as the build drives it
with labeler none (log-odds 0, d_p = estimated_pose_error): add_scan for every scan, then the
free-space pass, then the streamed decision read back scan by scan (what the metrics, the
labels and the PLY write do). Every ``--every`` scans and at the end of each stage the table
gets the resident memory, the peak of the process (VmHWM) and the voxels; the peak is reset
(``/proc/self/clear_refs``) at the start of each stage after integration, so each stage row
shows its own peak. The rows also give what the integrator holds in memory and what it has
written to the work folder: the areas of the voxel index and of the guard's cells resident
and written out (``AreaIndex``), the pages of per-id state resident and written out
(``PagedArray``), and the work folder's size on disk. Prints a Markdown table with the
machine, the command and the growth per scan and bytes per voxel.

``--labelled``: every scan gets ground truth (a synthetic moving flag on a seeded random 5 %
of its points: the scan has no labels; the scores mean nothing, their cost is a labelled
drive's) and the build's stages after the decision run as the build runs them, each with its
own peak row: the metrics (``score_streamed`` of every scan's ``scan_truth``, its spill files in
the work folder), the PLY maps (``write_maps``) and the ``dynamicmap`` PCD, then the labels.
Also runs on an older tree (``PYTHONPATH=<older checkout>``): a ``score_streamed`` without
``work_dir`` is called without it.
"""

from __future__ import annotations

import argparse
import inspect
import logging
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import machine, resident_mb
from real_mos_check import odometry_poses

from staticmap.datasets import open_sequence
from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.pipeline import outputs
from staticmap.pipeline.report import peak_memory_mb
from staticmap.pipeline.scoring import scan_truth, score_streamed

DEFAULT_DRIVE = Path(__file__).resolve().parents[2] / "shared/data/kitti360_drive"


def reset_peak() -> bool:
    """Start a new VmHWM at the current RSS (Linux); False where the kernel does not allow it."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def paged_state(integrator: VoxelMapIntegrator) -> dict[str, int]:
    """Areas and pages resident now, and written out so far, over the whole integrator."""
    areas = [integrator.index, integrator.guard.cells]
    pages = [
        integrator.voxel_keys,
        integrator.cap.point_count,
        integrator.cap.used,
        integrator.guard._hit_scans,
        integrator.guard._first_scan,
        integrator.guard._last_scan,
        *integrator.flags.all_pages(),
    ]
    return {
        "areas": sum(len(a._areas) for a in areas),
        "areas out": sum(a.spilled for a in areas),
        "pages": sum(p.resident for p in pages),
        "pages out": sum(p.spilled for p in pages),
    }


def folder_mb(folder: Path) -> float:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file()) / 2**20


class Rows:
    def __init__(self, folder: Path):
        self.rows: list[tuple] = []
        self.folder = folder
        self.start = time.perf_counter()

    def sample(self, label, integrator: VoxelMapIntegrator) -> None:
        self.rows.append(
            (
                label,
                resident_mb(),
                peak_memory_mb(),
                len(integrator.index),
                time.perf_counter() - self.start,
                paged_state(integrator),
                folder_mb(self.folder),
            )
        )


def labelled_stages(integrator: VoxelMapIntegrator, folder: Path, rows: Rows):
    """The build's metrics and outputs stages, each with its own peak row: the scores."""
    result = integrator.streamed()
    reset_peak()
    work = (
        {"work_dir": folder} if "work_dir" in inspect.signature(score_streamed).parameters else {}
    )
    scores = score_streamed(
        result,
        integrator.index,
        integrator.config.voxel_size,
        scan_truth(integrator, set(integrator.scans)),
        **work,
    )
    rows.sample("end of metrics", integrator)
    out = folder / "out"
    out.mkdir()
    reset_peak()
    outputs.write_maps(out, result)
    rows.sample("end of the PLY maps", integrator)
    reset_peak()
    outputs.write_dynamicmap_output(out, result, "staticmap")
    rows.sample("end of the dynamicmap PCD", integrator)
    return scores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replays", type=int, default=30)
    parser.add_argument("--every", type=int, default=30)
    parser.add_argument("--shift", type=float, default=400.0, help="metres in x per replay")
    parser.add_argument("--drive", type=Path, default=DEFAULT_DRIVE)
    parser.add_argument(
        "--poses-cache", type=Path, default=Path("/tmp/kitti360_drive_odometry.npy")
    )
    parser.add_argument(
        "--tile-voxels",
        type=int,
        default=None,
        help="integrator.free_space_tile_voxels (default: the config's)",
    )
    parser.add_argument(
        "--labelled",
        action="store_true",
        help="synthetic ground truth on every scan; metrics and outputs stages",
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    logging.getLogger("staticmap.integrator.map").setLevel(logging.INFO)  # the groups of tiles
    logging.getLogger("staticmap.pipeline.scoring").setLevel(logging.INFO)  # the spilled records
    if not (args.drive / "velodyne").is_dir():
        sys.exit(
            f"{args.drive / 'velodyne'} not found: the benchmark needs the real KITTI-360 scans"
        )
    sequence = open_sequence(args.drive / "velodyne")
    poses = odometry_poses(sequence, args.poses_cache)
    scans = [sequence[k] for k in range(len(sequence))]
    local = [scan.world_points(pose) for scan, pose in zip(scans, poses)]
    config = IntegratorConfig().for_pose_source("odometry")
    update = {}
    if args.tile_voxels is not None and "free_space_tile_voxels" in IntegratorConfig.model_fields:
        update["free_space_tile_voxels"] = args.tile_voxels
    config = config.model_copy(update=update)
    with tempfile.TemporaryDirectory() as folder:
        rows = Rows(Path(folder))
        integrator = VoxelMapIntegrator(config, folder)
        count = 0
        truth = np.random.default_rng(0)
        for replay in range(args.replays):
            shift = np.array([replay * args.shift, 0.0, 0.0])
            for scan, pose, world in zip(scans, poses, local):
                moving_gt = truth.random(len(world)) < 0.05 if args.labelled else None
                integrator.add_scan(
                    count,
                    world + shift,
                    pose[:3, 3] + shift,
                    np.zeros(len(world), np.float32),
                    scan.intensity,
                    moving_gt=moving_gt,
                    timestamp=count * 0.1,
                )
                count += 1
                if count % args.every == 0:
                    rows.sample(count, integrator)
        integrated = len(rows.rows)
        reset = reset_peak()
        integrator.integrate_free_space()
        rows.sample("end of free space", integrator)
        scores = labelled_stages(integrator, Path(folder), rows) if args.labelled else None
        reset_peak()
        moving = kept = labelled = 0
        for chunk in integrator.streamed().chunks():
            moving += int(chunk.moving.sum())
            kept += len(chunk.moving)
        for _index, labels in integrator.scan_labels():
            labelled += int(labels.sum())
        rows.sample("end of decision (metrics, labels, write)", integrator)
        # the guard decided for every voxel (the build asks it about MOS-flagged voxels only,
        # none here): the counts to compare with a former run; after the table's rows
        integrator.decide_guard(everywhere=True)
        flags = {name: paged.sum() for name, paged in integrator.flags.pages.items()}
    print(f"machine: {machine()}")
    print("command: python " + " ".join(sys.argv))
    print(
        f"scans {count:,}, voxels {len(integrator.index):,}, raw map points {kept:,} "
        f"({moving:,} removed), points labelled moving {labelled:,}, d_p {config.pose_error}, "
        f"peak reset per stage: {reset}"
    )
    if scores is not None:
        print(f"scores (synthetic labels): {scores}")
    print(
        f"check: void voxels {flags['void']:,}, held-out void "
        f"{flags.get('held_out_void', 0):,}, guarded {flags['guarded']:,}, "
        f"guard seen-free tally {int(integrator.guard.free_scans.sum()):,}, "
        f"free_space_tile_voxels {getattr(config, 'free_space_tile_voxels', None)}"
    )
    print()
    print(
        "| scans read | RSS now [MB] | peak [MB] | voxels | elapsed [s] | areas resident "
        "/ written | pages resident / written | work folder [MB] |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for label, now, peak, voxels, elapsed, paged, disk in rows.rows:
        print(
            f"| {label} | {now:,.0f} | {peak:,.0f} | {voxels:,} | {elapsed:,.0f} | "
            f"{paged['areas']} / {paged['areas out']:,} | {paged['pages']} / "
            f"{paged['pages out']:,} | {disk:,.0f} |"
        )
    body = rows.rows[:integrated]
    if len(body) >= 4:
        (k0, r0, _, v0, *_), (k1, r1, _, v1, *_) = body[len(body) // 2], body[-1]
        print(
            f"\nsecond half of integration: {(v1 - v0) / (k1 - k0):,.0f} voxels/scan, "
            f"RSS {(r1 - r0) / (k1 - k0):+.3f} MB/scan, "
            f"{(r1 - r0) * 2**20 / max(v1 - v0, 1):.0f} bytes per new voxel"
        )
        free = rows.rows[integrated]
        print(
            f"free-space peak: {free[2] * 2**20 / free[3]:.0f} bytes per voxel "
            f"(the whole process over its voxels)"
        )


if __name__ == "__main__":
    main()
