"""CPU seconds per scan of the free-space cast inside a real build, the former per-scan path
against today's, on the same caster state.

Run: python benchmarks/bench_free_space_cast.py [DRIVE] [--repeat 3] [--out DIR]
     (DRIVE: default ../shared/data/kitti360_drive from the repository root; any `staticmap build` input)
Builds DRIVE with ``--labeler none`` up to the free-space pass (KISS-ICP poses, as the build
runs at d_p = 2), then casts every scan of every group in this one process, ``--repeat``
times per form, alternately: the former form (``reference_add_scan`` below: seen keys sorted,
the scan's hits dilated and looked up, the tally by binary search, the guard's seen cells from
the keys) and today's ``FreeSpaceCaster.cast``. Per form: the min over the repeats of the CPU
seconds (``time.process_time``) of ``FreeSpace.__init__`` (per group) and of the casts (per
scan), and whether both forms gave the same tallies (voxel and guard); then the set-up of the
process that casts second (it reads the first one's table: ``FreeSpace.save_table`` and
``with_table``). The build stops there.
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

from staticmap.integrator import casting
from staticmap.integrator import map as integrator_map
from staticmap.integrator.blocks import BlockSet
from staticmap.integrator.freespace import FreeSpace, dilate
from staticmap.integrator.rays import TRACKED, mark_free_space
from staticmap.integrator.store import read_points
from staticmap.integrator.voxels import lookup_sorted


class ReferenceFreeSpace(FreeSpace):
    """The former ``FreeSpace.__init__`` (main 62b3433): tracked keys, tallies, block table."""

    def __init__(self, occupied_keys, config):
        self.config, self.occupied = config, occupied_keys
        self.tracked = dilate(occupied_keys, config.pose_error)
        self.free_scans = np.zeros(len(self.tracked), np.int32)
        self.held_out_scans = np.zeros(len(self.tracked), np.int32)
        self.blocks = BlockSet(self.tracked)
        self.reference_state = self.blocks.table.view(np.uint8) * np.uint8(TRACKED)


def reference_add_scan(space: ReferenceFreeSpace, origin, points, hit_keys, held_out=False):
    """The former ``FreeSpace.add_scan`` (main 62b3433): returns the sorted seen keys."""
    slots = mark_free_space(origin, points, space.config, space.blocks, space.reference_state)
    space.reference_state[slots] = TRACKED
    seen = np.sort(space.blocks.slot_keys(slots))
    seen = seen[lookup_sorted(dilate(hit_keys, space.config.pose_error), seen) < 0]
    tally = space.held_out_scans if held_out else space.free_scans
    tally[np.searchsorted(space.tracked, seen)] += 1
    return seen


def reference_add_free(guard, world_points, seen_keys, voxel_size):
    """The former ``PersistenceGuard.add_free`` (main 62b3433)."""
    if len(guard.free_scans) < len(guard.cells):
        guard.free_scans = np.zeros(len(guard.cells), np.int32)
    seen = guard.cell_of_voxels(seen_keys, voxel_size)
    hit = guard.cells.lookup(guard.cell_keys(world_points))
    seen = np.setdiff1d(seen[seen >= 0], hit)
    guard.free_scans[seen] += 1


def reference_cast(caster, files, held_out) -> tuple[float, float, list]:
    """The former ``FreeSpaceCaster.cast`` of every chunk: (setup s, cast s, tallies)."""
    setup = cast = 0.0
    tallies = []
    for chunk in range(len(caster.plan.chunks)):
        group, positions = caster.plan.chunk(chunk)
        if group != caster.group:
            if caster.space is not None:
                tallies.append(caster.space.free_scans.copy())
            start = time.process_time()
            caster._members = caster.plan.members(caster.index, group)
            caster.index.release()
            caster.space = ReferenceFreeSpace(caster._members[0], caster.config)
            caster.group = group
            setup += time.process_time() - start
        occupied = caster._members[0]
        for position in positions.tolist():
            start = time.process_time()
            points, voxel = read_points(files[position])
            seen = reference_add_scan(
                caster.space,
                caster.origins[position],
                points,
                caster.voxel_keys.gather(voxel),
                held_out[position],
            )
            if not held_out[position]:
                seen = seen[lookup_sorted(occupied, seen) >= 0]
                reference_add_free(caster.guard, points, seen, caster.config.voxel_size)
            cast += time.process_time() - start
    tallies.append(caster.space.free_scans.copy())
    return setup, cast, tallies


def new_cast(caster, files, held_out) -> tuple[float, float, list]:
    """Today's ``FreeSpaceCaster.cast``, timed around its group set-up and its scans."""
    times = {"setup": 0.0}
    tallies = []
    enter = caster._enter

    def timed_enter(group):
        if group != caster.group and caster.space is not None:
            tallies.append(caster.space.free_scans.copy())
        start = time.process_time()
        enter(group)
        times["setup"] += time.process_time() - start

    caster._enter = timed_enter
    start = time.process_time()
    caster.cast(files, held_out, casting.LocalClaims())
    total = time.process_time() - start
    tallies.append(caster.space.free_scans.copy())
    caster._enter = enter
    return times["setup"], total - times["setup"], tallies


def measure(integrator, repeat: int, command: str) -> None:
    held_out = [integrator.held_out(p) for p in range(len(integrator.scans))]
    files = [integrator.store.scan_file(index) for index in integrator.scans]
    origins = np.array([integrator.store.origins[i] for i in integrator.scans]).reshape(-1, 3)
    plan = casting.FreeSpacePlan(
        integrator.config,
        integrator.index,
        integrator.guard,
        origins,
        integrator.work_dir,
        casting.CHUNK_SCANS,
    )
    for paged in (integrator.index, integrator.voxel_keys, integrator.guard):
        paged.flush()
    casts = sum(len(s) for s in plan.scans)
    rows = {"former (main 62b3433)": reference_cast, "today": new_cast}
    if os.environ.get("BENCH_PROFILE"):  # where today's cast goes (cProfile, one pass)
        import cProfile
        import pstats

        caster = casting.FreeSpaceCaster(
            integrator.config,
            integrator.index,
            integrator.guard,
            origins,
            plan,
            integrator.voxel_keys,
        )
        new_cast(caster, files, held_out)
        caster.space = caster.group = caster._members = None
        profile = cProfile.Profile()
        profile.runcall(new_cast, caster, files, held_out)
        pstats.Stats(profile).sort_stats("tottime").print_stats(25)
        caster.space = caster.group = caster._members = None
    best = {name: [np.inf, np.inf] for name in rows}
    results = {}
    for _ in range(repeat):
        for name, form in rows.items():
            caster = casting.FreeSpaceCaster(
                integrator.config,
                integrator.index,
                integrator.guard,
                origins,
                plan,
                integrator.voxel_keys,
            )
            setup, cast, tallies = form(caster, files, held_out)
            best[name] = [min(best[name][0], setup), min(best[name][1], cast)]
            results[name] = (tallies, caster.guard.free_scans.copy())
            caster.space = caster.group = caster._members = None
    shared = table_times(integrator, plan, repeat)
    (old_t, old_g), (new_t, new_g) = results.values()
    same = (
        len(old_t) == len(new_t)
        and all((a == b).all() for a, b in zip(old_t, new_t))
        and (old_g == new_g).all()
    )
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}, numpy {np.__version__}"
    )
    print(f"command: {command}")
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.2f}")
    print(
        f"{len(integrator.scans)} scans, {plan.count} group(s), {casts} scan casts, "
        f"min of {repeat}; tallies and guard counts identical: {same}"
    )
    print()
    print("| form | FreeSpace set-up CPU s per group | cast CPU s per scan |")
    print("|---|---|---|")
    for name, (setup, cast) in best.items():
        print(f"| {name} | {setup / plan.count:.3f} | {cast / casts:.4f} |")
    print(
        f"| today, the second process (``FreeSpace.with_table``; the first's "
        f"``save_table`` {shared[0]:.3f}) | {shared[1]:.3f} | - |"
    )


def table_times(integrator, plan, repeat: int) -> tuple[float, float]:
    """CPU s (min of ``repeat``) of writing group 0's table and of reading it back as the
    second process does."""
    keys, _ids = plan.members(integrator.index, 0)
    integrator.index.release()
    space = FreeSpace(keys, integrator.config)
    path = integrator.work_dir / "bench_table.pkl"
    save = load = np.inf
    for _ in range(repeat):
        start = time.process_time()
        space.save_table(path)
        save = min(save, time.process_time() - start)
        start = time.process_time()
        FreeSpace.with_table(path, keys, integrator.config)
        load = min(load, time.process_time() - start)
    path.unlink()
    return save, load


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "drive",
        nargs="?",
        default=str(
            Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti360_drive"
        ),
    )
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--out", type=Path, default=Path(tempfile.gettempdir()) / "bench_free_space_cast_out"
    )
    args = parser.parse_args()
    command = "python " + " ".join(sys.argv)

    class Stop(Exception):
        pass

    def patched(self, progress=None, helper=None):
        measure(self, args.repeat, command)
        raise Stop

    integrator_map.VoxelMapIntegrator.integrate_free_space = patched
    from staticmap.cli import main as cli_main

    sys.argv = [
        "staticmap",
        "build",
        args.drive,
        "--labeler",
        "none",
        "--out",
        str(args.out),
        "--overwrite",
    ]
    try:
        cli_main()
    except Stop:
        pass
    except SystemExit as exit_:
        if exit_.code:
            raise


if __name__ == "__main__":
    main()
