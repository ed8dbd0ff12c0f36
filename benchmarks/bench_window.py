"""CPU seconds of the MambaMOS network per 8-scan window of the real KITTI-360 scans, 1 torch thread.

The labeler of ``staticmap build`` runs ``predict_window`` on windows of 8 scans (~970k points,
the shipped ``cpu`` preset weights); this times exactly that call, CPU time of the process
(``time.process_time``), after one warm-up call (numba loads its cache then). Each code tree runs
in its own subprocess (``PYTHONPATH=<tree>``), so a baseline archive and the working tree are
measured in the same run, alternately, on the same windows. Besides the whole call, each
window's parts are timed one by one as ``predict_window`` runs them: the transforms into the
current frame (``scans_to_current_frame``), ``window_to_point`` and the network's forward.
``--blas-threads N`` runs the children with ``OMP_NUM_THREADS=N`` (default 1; 0 leaves the
variable unset, as a plain ``staticmap build`` runs: OpenBLAS then starts one thread a core).
``--profile`` prints the torch profiler's table of one window of the first tree (the baseline
when given) instead. Run from the repository root:

    python benchmarks/bench_window.py [--baseline /tmp/base5] [--repeat 3] [--windows 15 23]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from _common import machine, tree_environment

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti360_drive"
ROOT = Path(__file__).resolve().parents[1]


def child(args: argparse.Namespace) -> None:
    """Time the windows in this process (the tree is whatever ``mambamos`` imports here)."""
    import torch

    torch.set_num_threads(1)
    import mambamos
    from mambamos.checkpoint import load_model
    from mambamos.inference.predict import predict_window
    from mambamos.weights import DEFAULT_WEIGHTS
    from staticmap.datasets import open_sequence
    from staticmap.poses.pipeline import PosesConfig, estimate_poses

    sequence = open_sequence(str(args.data))
    poses = estimate_poses(sequence, PosesConfig(detect_loops=False), progress=False).odometry.poses
    model = load_model(DEFAULT_WEIGHTS)
    windows = []
    for last in args.windows:
        frames = [max(last - i, 0) for i in range(8)]
        windows.append(([sequence[i] for i in frames], [poses[i] for i in frames]))
    predict_window(model, *windows[0])  # warm-up: numba cache loads, allocator grows
    if args.profile:
        from torch.profiler import ProfilerActivity, profile

        with profile(activities=[ProfilerActivity.CPU]) as prof:
            predict_window(model, *windows[0])
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=45))
        return
    times = []
    parts: dict[str, list[float]] = {"transforms": [], "window_to_point": [], "forward": []}
    for _ in range(args.repeat):
        for scans, window_poses in windows:
            start = time.process_time()
            predict_window(model, scans, window_poses)
            times.append(time.process_time() - start)
            for name, seconds in window_parts(model, scans, window_poses).items():
                parts[name].append(seconds)
    points = sum(len(scan.points) for scan in windows[0][0])
    print(
        json.dumps(
            {
                "tree": str(Path(mambamos.__file__).parents[1]),
                "times": times,
                "parts": parts,
                "points": points,
            }
        )
    )


def window_parts(model, scans, poses) -> dict[str, float]:
    """CPU seconds of each step of ``predict_window`` (its arguments as it calls them)."""
    import torch

    from mambamos.data import scans_to_current_frame, window_to_point

    seconds = {}
    start = time.process_time()
    points = scans_to_current_frame(scans, poses)
    seconds["transforms"] = time.process_time() - start
    start = time.process_time()
    point, _ = window_to_point(
        points,
        [scan.intensity for scan in scans],
        grid_size=model.config.grid_size,
        num_scans=model.config.num_scans,
        generator=torch.Generator().manual_seed(0),
        mode="random",
    )
    seconds["window_to_point"] = time.process_time() - start
    start = time.process_time()
    with torch.inference_mode():
        model(point)
    seconds["forward"] = time.process_time() - start
    return seconds


def run_tree(tree: Path, args: argparse.Namespace) -> dict | None:
    env = tree_environment(tree, args.blas_threads)
    command = [
        sys.executable,
        __file__,
        "--child",
        "--repeat",
        str(args.repeat),
        "--data",
        str(args.data),
        "--windows",
        *map(str, args.windows),
    ] + (["--profile"] if args.profile else [])
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    if args.profile:
        print(done.stdout)
        return None
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--baseline", type=Path, help="another source tree to time alongside this one"
    )
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--rounds", type=int, default=2, help="alternations of baseline and this tree"
    )
    parser.add_argument(
        "--windows",
        type=int,
        nargs="+",
        default=[15, 23],
        help="last frame of each timed window (frames last-7..last)",
    )
    parser.add_argument("--data", type=Path, default=DATA)
    parser.add_argument(
        "--blas-threads",
        type=int,
        default=1,
        help="OMP_NUM_THREADS of the children (0: unset, OpenBLAS's default)",
    )
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args)
        return
    if not (args.data / "velodyne").is_dir():
        sys.exit(f"{args.data}: no velodyne/ folder (the real KITTI-360 scans); nothing to time")
    trees = ([("baseline", args.baseline)] if args.baseline else []) + [("this tree", ROOT)]
    if args.profile:
        run_tree(trees[0][1], args)
        return
    results: dict[str, list[float]] = {name: [] for name, _ in trees}
    parts: dict[str, dict[str, list[float]]] = {name: {} for name, _ in trees}
    points = 0
    for _ in range(args.rounds):
        for name, tree in trees:
            result = run_tree(tree, args)
            results[name] += result["times"]
            for part, times in result["parts"].items():
                parts[name].setdefault(part, []).extend(times)
            points = result["points"]
    print(f"# {machine()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"# python benchmarks/bench_window.py {' '.join(sys.argv[1:])}")
    threads = args.blas_threads or "unset"
    print(
        f"# windows ending at frames {args.windows} of {args.data} ({points} points in the first), "
        f"1 torch thread, OMP_NUM_THREADS {threads}"
    )
    print(
        f"{'tree':<12} {'part':<16} {'runs':>5} {'min CPU s':>10} {'median CPU s':>13} {'max CPU s':>10}"
    )
    for name, times in results.items():
        rows = [("predict_window", times)] + list(parts[name].items())
        for part, values in rows:
            values = sorted(values)
            print(
                f"{name:<12} {part:<16} {len(values):>5} {values[0]:>10.3f} "
                f"{values[len(values) // 2]:>13.3f} {values[-1]:>10.3f}"
            )


if __name__ == "__main__":
    main()
