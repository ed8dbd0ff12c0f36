"""The whole `staticmap build`: scans per second and seconds per stage, before and after.

Run: python benchmarks/bench_pipeline.py [--baseline DIR [--baseline-title TEXT]] [--frames 60]
     [--stride 4] [--sequences seed31 kitti360] [--kitti360 PATH] [--out bench_pipeline_out]
     [--rows all|default] [--repeat 1]

Every row is one full build (smoothed poses: KISS-ICP, loop closures, the pose graph; MambaMOS
with the shipped weights; integration; the free-space pass; every output, labels and picture
included) in a fresh process, so its memory and its CPU seconds are its own. Rows:

* ``today``: the code in ``--baseline`` (a checkout of the code before, e.g.
  ``git archive d7677f1 | tar -x -C /tmp/before``) with its own defaults, run with PYTHONPATH
  on that folder (``--baseline-title`` names it in the table);
* this code in one process (``pipeline.labeler_process false``) with every window (stride 1)
  and with ``labeler.stride`` = ``--stride`` (left out with ``--rows default``);
* this code with the labeler in its own process (the default), stride ``--stride``;
* references: KISS-ICP alone (the build's odometry, no loops or graph) and DUFOMap
  (free space only, 1 thread, on the KISS-ICP poses for a sequence without poses).

``--repeat N`` runs every build row N times, the rows of one round after the other (so a load
that changes in between touches every row alike), one table line per run.

Per stage: wall seconds per scan, and in brackets this process's CPU seconds per scan (the
labeler process's for "MOS" when it runs apart). "wall s" is the whole build as the user
waits for it (model loading, process start and the move of the output folder included).
Prints Markdown tables with the machine, the command, the load (`uptime`) before each row
and torch's threads, and the timeline of the last default build of each sequence (when each
stage of both processes started and ended: whether a core idles).

``--check-outputs`` (with ``--baseline``) builds each sequence once with the baseline code and
once with this code into ``--out`` (the simulated drive with its ground-truth poses, as
compare_removal.py runs it, and KITTI-360 with smoothed poses) and compares what they wrote:
every label file byte for byte, every column of both PLY maps, report.png, the poses, and the
report's counts and scores (SA / DA / AA). Identical outputs mean the AA of compare_removal's
sequences is unchanged without rerunning it.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STAGES = {
    "read": ("read",),
    "poses": ("poses",),
    "MOS": ("label",),
    "MOS wait": ("label wait",),
    "integrate": ("integrate",),
    "free space": ("free space",),
    "outputs": ("write poses", "metrics", "write", "picture", "picture wait"),
}
DUFOMAP_PARAMS = (0.1, 0.2, 1)  # as compare_removal.py: the paper's parameters


def _peaks() -> tuple[float, float]:
    """(this process's VmHWM, the largest reaped child's ru_maxrss) in MB."""
    from staticmap.pipeline.report import peak_memory_mb

    return peak_memory_mb(), resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024


def _cpu() -> float:
    """CPU seconds of this process and its reaped children (the labeler process)."""
    own, children = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def run_build(sequence: str, overrides: dict, frames: int, keep: str | None = None) -> dict:
    """One build (in this process); its report's seconds, wall, CPU and memory. ``keep``: the
    folder to build into (replaced), kept for ``--check-outputs``."""
    from staticmap.datasets import open_sequence
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig

    config = BuildConfig.model_validate(overrides)
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-") as out:
        start, cpu = time.perf_counter(), _cpu()
        report = build_static_map(
            open_sequence(sequence),
            config,
            Path(keep) if keep else Path(out) / "map",
            frames=f"0:{frames}",
            progress=False,
            overwrite=bool(keep),
        )
        wall, cpu = time.perf_counter() - start, _cpu() - cpu
    main, child = _peaks()
    return {
        "frames": report["frames"],
        "wall": wall,
        "cpu": cpu,
        "seconds": report["seconds"],
        "cpu_seconds": report.get("cpu_seconds", {}),
        "peak_mb": main,
        "child_peak_mb": child,
        "AA": report.get("AA"),
        "removed_points": report["removed_points"],
        "timeline": report.get("timeline", {}),
    }


def run_odometry_alone(sequence: str, frames: int) -> dict:
    """KISS-ICP over the scans as the build runs it (data-derived settings, no loops)."""
    import numpy as np

    from staticmap.datasets import open_sequence
    from staticmap.pipeline.inputs import FrameRange
    from staticmap.poses.pipeline import PosesConfig, resolve_config, run_odometry

    view = FrameRange(open_sequence(sequence), range(frames))
    start, cpu = time.perf_counter(), _cpu()
    config = resolve_config(PosesConfig(detect_loops=False), view)
    run = run_odometry(view, config.odometry, progress=False)
    wall, cpu = time.perf_counter() - start, _cpu() - cpu
    np.save(Path(tempfile.gettempdir()) / f"bench_pipeline_poses_{os.getpid()}.npy", run.poses)
    return {
        "frames": frames,
        "wall": wall,
        "cpu": cpu,
        "peak_mb": _peaks()[0],
        "poses_file": str(Path(tempfile.gettempdir()) / f"bench_pipeline_poses_{os.getpid()}.npy"),
    }


def run_dufomap(sequence: str, frames: int, poses_file: str | None) -> dict:
    """DUFOMap (1 thread): insert every scan, propagate, segment every scan."""
    import numpy as np
    from dufomap import dufomap

    from staticmap.datasets import open_sequence

    data = open_sequence(sequence)
    poses = np.load(poses_file) if data.poses is None else np.asarray(data.poses)[:frames]
    start, cpu = time.perf_counter(), _cpu()
    mapper = dufomap(*DUFOMAP_PARAMS, num_threads=1)
    for k in range(frames):
        mapper.run(
            data[k].world_points(poses[k]).astype(np.float64), poses[k], cloud_transform=False
        )
    mapper.oncePropagateCluster(if_propagate=True, if_cluster=False)
    for k in range(frames):
        mapper.segment(
            data[k].world_points(poses[k]).astype(np.float64), poses[k], cloud_transform=False
        )
    wall, cpu = time.perf_counter() - start, _cpu() - cpu
    return {"frames": frames, "wall": wall, "cpu": cpu, "peak_mb": _peaks()[0]}


def in_fresh_process(tree: Path | None, job: dict) -> dict:
    """``job`` run by this script in a new interpreter (PYTHONPATH ``tree`` when given)."""
    env = dict(
        os.environ,
        OMP_NUM_THREADS="1",
        MKL_NUM_THREADS="1",
        OPENBLAS_NUM_THREADS="1",
        GLOG_minloglevel="2",
    )
    if tree is not None:  # first on the path, before the installed staticmap
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(tree), env.get("PYTHONPATH")]))
    done = subprocess.run(
        [sys.executable, __file__, "--job", json.dumps(job)],
        env=env,
        capture_output=True,
        text=True,
    )
    if done.returncode:
        raise RuntimeError(f"{job['kind']} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def rows_for(args, sequence: str) -> list[tuple[str, Path | None, dict]]:
    """(title, code folder, job) of every row of one sequence."""
    here = Path(__file__).resolve().parent.parent
    build = {"kind": "build", "sequence": sequence, "frames": args.frames}
    every, strided = {"labeler": {"stride": 1}}, {"labeler": {"stride": args.stride}}
    serial = {"pipeline": {"labeler_process": False}}
    builds = []
    if args.baseline is not None:
        builds.append((args.baseline_title, args.baseline, build))
    if args.rows == "all":
        builds += [
            (
                "new code, one process, every window",
                here,
                {**build, "overrides": {**serial, **every}},
            ),
            (
                f"new code, one process, stride {args.stride}",
                here,
                {**build, "overrides": {**serial, **strided}},
            ),
        ]
    builds.append(
        (f"new code, labeler process, stride {args.stride}", here, {**build, "overrides": strided})
    )
    rows = []
    for run in range(args.repeat):
        rows += [
            (title if args.repeat == 1 else f"{title} (run {run + 1})", tree, job)
            for title, tree, job in builds
        ]
    return rows + [
        (
            "reference: KISS-ICP alone",
            here,
            {"kind": "odometry", "sequence": sequence, "frames": args.frames},
        ),
        (
            "reference: DUFOMap (free space only, 1 thread)",
            here,
            {"kind": "dufomap", "sequence": sequence, "frames": args.frames},
        ),
    ]


def _cell(row: dict, keys: tuple[str, ...]) -> str:
    frames = row["frames"]
    wall = [row.get("seconds", {}).get(k) for k in keys]
    if all(w is None for w in wall):
        return "-"
    text = f"{sum(w or 0.0 for w in wall) / frames:.3f}"
    cpu = [row.get("cpu_seconds", {}).get(k) for k in keys]
    if any(c is not None for c in cpu):
        text += f" ({sum(c or 0.0 for c in cpu) / frames:.3f})"
    return text


def _count(value) -> str:
    return "-" if value is None else f"{value:,}"


def table(results: list[dict]) -> str:
    lines = [
        "| sequence | row | scans | wall s | scans/s | CPU s/scan | "
        + " | ".join(STAGES)
        + " | removed points | peak MB (labeler) | load |",
        "|---|---|---|---|---|---|" + "---|" * len(STAGES) + "---|---|---|",
    ]
    for r in results:
        peak = f"{r['peak_mb']:.0f}"
        if r.get("child_peak_mb"):
            peak += f" ({r['child_peak_mb']:.0f})"
        stages = " | ".join(_cell(r, keys) for keys in STAGES.values())
        lines.append(
            f"| {r['sequence']} | {r['title']} | {r['frames']} | {r['wall']:.1f} "
            f"| {r['frames'] / r['wall']:.2f} | {r['cpu'] / r['frames']:.3f} | {stages} "
            f"| {_count(r.get('removed_points'))} | {peak} | {r['load']} |"
        )
    return "\n".join(lines)


REPORT_SAME = (
    "raw_points",
    "static_points",
    "removed_points",
    "removed_by_mos_only",
    "removed_by_free_space_only",
    "removed_by_both",
    "guard_kept_against_mos",
    "held_out_ghosts_before",
    "held_out_ghosts_after",
    "voxels",
    "SA",
    "DA",
    "AA",
    "ground_truth",
)


def compare_outputs(a: Path, b: Path) -> list[tuple[str, str]]:
    """(what, "same" or how it differs) for the outputs of two builds."""
    import numpy as np

    from staticmap.io.ply import read_ply

    rows = []
    labels_a, labels_b = sorted((a / "labels").iterdir()), sorted((b / "labels").iterdir())
    differ = [x.name for x, y in zip(labels_a, labels_b) if x.read_bytes() != y.read_bytes()]
    same_names = [x.name for x in labels_a] == [y.name for y in labels_b]
    rows.append(
        (
            f"labels/*.label ({len(labels_a)} files)",
            "same bytes"
            if same_names and not differ
            else f"DIFFER: {len(differ)} files, names same: {same_names}",
        )
    )
    for name in ("static_map.ply", "raw_map.ply"):
        ply_a, ply_b = read_ply(a / name), read_ply(b / name)
        bad = [c for c in ply_a if c not in ply_b or not np.array_equal(ply_a[c], ply_b[c])]
        what = f"{name} ({len(next(iter(ply_a.values()))):,} points, columns {' '.join(ply_a)})"
        same = not bad and ply_a.keys() == ply_b.keys()
        rows.append((what, "same columns" if same else f"DIFFER: {bad}"))
    for name in ("report.png", "poses.txt", "poses_tum.txt"):
        same = (a / name).read_bytes() == (b / name).read_bytes()
        if not same and name != "report.png":  # KISS-ICP's sums differ in the 15th digit
            poses_a, poses_b = (np.loadtxt(folder / name) for folder in (a, b))
            rows.append((name, f"max difference {np.abs(poses_a - poses_b).max():.1e}"))
        else:
            rows.append((name, "same bytes" if same else "DIFFER"))
    report_a, report_b = (json.loads((f / "report.json").read_text()) for f in (a, b))
    bad = [k for k in REPORT_SAME if report_a.get(k) != report_b.get(k)]
    shown = ", ".join(f"{k} {report_a[k]}" for k in ("SA", "DA", "AA") if k in report_a)
    rows.append(
        (
            "report.json counts and scores" + (f" ({shown})" if shown else ""),
            "same" if not bad else f"DIFFER: {bad}",
        )
    )
    return rows


def check_outputs(args) -> None:
    """Build each sequence with the baseline code and this code, keep both, compare."""
    from _sequences import drive, ensure_sequence

    here = Path(__file__).resolve().parent.parent
    print(f"machine: {machine()}")
    print("command: python " + " ".join(sys.argv))
    print()
    print("| sequence | output | baseline against this code |")
    print("|---|---|---|")
    for name in args.sequences:
        if name == "kitti360":
            sequence, title, frames = str(args.kitti360), "KITTI-360 (smoothed poses)", 30
            overrides = {}
        else:
            sequence = str(ensure_sequence(args.out / name, drive(args.frames, seed=31)))
            title, frames = "simulated seed 31 (ground-truth poses)", args.frames
            overrides = {"poses": {"source": "ground-truth"}}
        folders = []
        for tag, tree in (("baseline", args.baseline), ("new", here)):
            folder = (args.out / "check_outputs" / f"{name}_{tag}").resolve()
            in_fresh_process(
                tree,
                {
                    "kind": "build",
                    "sequence": sequence,
                    "frames": frames,
                    "overrides": overrides,
                    "keep": str(folder),
                },
            )
            folders.append(folder)
        for what, verdict in compare_outputs(*folders):
            print(f"| {title} | {what} | {verdict} |")
    print(f"\nuptime at the end: {uptime()}")


def timeline_table(row: dict) -> str:
    """When each stage of one build ran, in seconds since it began (both processes)."""
    lines = [
        f"Timeline of {row['sequence']}, {row['title']} (wall {row['wall']:.1f} s):",
        "",
        "| stage | process | start s | end s |",
        "|---|---|---|---|",
    ]
    for stage, (start, end) in row["timeline"].items():
        process = "labeler" if stage.endswith("labeler process") else "build"
        name = stage.removesuffix(", labeler process")
        lines.append(f"| {name} | {process} | {start:.2f} | {end:.2f} |")
    return "\n".join(lines)


def machine() -> str:
    names = [
        line.split(":", 1)[1].strip()
        for line in Path("/proc/cpuinfo").read_text().splitlines()
        if line.startswith("model name")
    ]
    import torch

    return (
        f"{names[0] if names else platform.machine()}, {os.cpu_count()} cores, python "
        f"{platform.python_version()}, torch {torch.__version__} (the build's MambaMOS runs "
        "labeler.threads = 1 torch thread per process; OMP/MKL threads 1)"
    )


def uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--stride", type=int, default=4)
    parser.add_argument("--baseline", type=Path, help="folder with the code before (today)")
    parser.add_argument(
        "--baseline-title",
        default="today (baseline code, its defaults)",
        help="the baseline row's name in the table",
    )
    parser.add_argument(
        "--rows",
        choices=["all", "default"],
        default="all",
        help="default: of this code only the default build (labeler process)",
    )
    parser.add_argument("--repeat", type=int, default=1, help="runs of every build row")
    parser.add_argument(
        "--sequences", nargs="+", default=["seed31", "kitti360"], choices=["seed31", "kitti360"]
    )
    parser.add_argument(
        "--kitti360",
        type=Path,
        default=Path(__file__).resolve().parents[2] / "shared/data/kitti360_drive",
    )
    parser.add_argument("--out", type=Path, default=Path("bench_pipeline_out"))
    parser.add_argument(
        "--check-outputs",
        action="store_true",
        help="compare the outputs of the baseline code and this code (no timing)",
    )
    parser.add_argument("--job", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.job:  # one row, in this fresh process
        job = json.loads(args.job)
        if job["kind"] == "build":
            result = run_build(
                job["sequence"], job.get("overrides", {}), job["frames"], job.get("keep")
            )
        elif job["kind"] == "odometry":
            result = run_odometry_alone(job["sequence"], job["frames"])
        else:
            result = run_dufomap(job["sequence"], job["frames"], job.get("poses_file"))
        print(json.dumps(result))
        return
    if args.check_outputs:
        if args.baseline is None:
            parser.error("--check-outputs compares with --baseline")
        check_outputs(args)
        return
    from _sequences import drive, ensure_sequence

    print(f"machine: {machine()}")
    print("command: python " + " ".join(sys.argv))
    results = []
    for name in args.sequences:
        if name == "kitti360":
            if not (args.kitti360 / "velodyne").is_dir():
                print(f"note: {args.kitti360} not found: the KITTI-360 rows are skipped")
                continue
            sequence, title, frames = str(args.kitti360), "KITTI-360, 64 beams (real)", 30
        else:  # the 64-beam drive of compare_removal.py's seed 31
            sequence = str(ensure_sequence(args.out / name, drive(args.frames, seed=31)))
            title, frames = "simulated seed 31, 64 beams", args.frames
        poses_file = None
        for row_title, tree, job in rows_for(args, sequence):
            job = dict(job, frames=min(job["frames"], frames))
            if job["kind"] == "dufomap":
                if importlib.util.find_spec("dufomap") is None:
                    print(
                        "note: dufomap is not installed (pip install -e '.[bench]'): no DUFOMap row"
                    )
                    continue
                job["poses_file"] = poses_file
            load = uptime().split("load average:")[-1].strip()
            row = in_fresh_process(tree, job)
            poses_file = row.get("poses_file", poses_file)
            results.append({**row, "sequence": title, "title": row_title, "load": load})
            print(
                f"  {title}: {row_title}: {row['frames'] / row['wall']:.2f} scans/s (load {load})",
                file=sys.stderr,
                flush=True,
            )
    print()
    print(table(results))
    for sequence in dict.fromkeys(r["sequence"] for r in results):  # the last run of this code
        runs = [
            r
            for r in results
            if r["sequence"] == sequence
            and r.get("timeline")
            and r["title"].startswith("new code, labeler process")
        ]
        if runs:
            print("\n" + timeline_table(runs[-1]))
    print(f"\nuptime at the end: {uptime()}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_pipeline.json").write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
