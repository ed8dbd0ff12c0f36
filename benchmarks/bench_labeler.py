"""CPU seconds of the MambaMOS labeler over the 30 real KITTI-360 scans, as the build's labeler
process runs it: ``make_labeler`` (torch's import, the weights), then ``label`` over every scan
with its odometry pose (window 8, stride 4: 8 windows), each tree in a fresh process.

The poses are estimated once (KISS-ICP, no loops) and handed to every child, so the children
time only the labeller. Reported per child: the process's CPU seconds up to the labeller
(imports, ``make_labeler``), the first window (numba's first-call set-up and kernel loads
included), the later windows (min and median per window), the whole ``label`` loop, and the
whole process. ``--blas-threads 0`` leaves ``OMP_NUM_THREADS`` unset, as a plain ``staticmap
build`` runs (OpenBLAS then starts one thread a core); 1 is what ``bench_pipeline.py`` sets.
Run from the repository root:

    python benchmarks/bench_labeler.py --baseline /tmp/base [--rounds 2] [--blas-threads 1 0]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine, tree_environment

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti360_drive"
ROOT = Path(__file__).resolve().parents[1]


def child(args: argparse.Namespace) -> None:
    """Label the drive in this process (the tree is whatever ``staticmap`` imports here)."""
    import numpy as np

    from staticmap.datasets import open_sequence
    from staticmap.labelers.base import make_labeler
    from staticmap.labelers.config import LabelerConfig

    sequence = open_sequence(str(args.data))
    poses = np.load(args.poses)
    labeler = make_labeler(LabelerConfig())
    ready = time.process_time()
    windows: list[float] = []
    predict = labeler.predict

    def timed(window, window_poses):
        start = time.process_time()
        out = predict(window, window_poses)
        windows.append(time.process_time() - start)
        return out

    labeler.predict = timed  # the instance's bound method: what label() passes on
    start = time.process_time()
    for _ in labeler.label((sequence[i], poses[i]) for i in range(len(sequence))):
        pass
    label = time.process_time() - start
    print(
        json.dumps(
            {"ready": ready, "windows": windows, "label": label, "total": time.process_time()}
        )
    )


def run_tree(tree: Path, args: argparse.Namespace, threads: int) -> dict:
    env = tree_environment(tree, threads)
    command = [
        sys.executable,
        __file__,
        "--child",
        "--data",
        str(args.data),
        "--poses",
        str(args.poses),
    ]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def estimate(data: Path, out: Path) -> None:
    import numpy as np

    from staticmap.datasets import open_sequence
    from staticmap.poses.pipeline import PosesConfig, estimate_poses

    sequence = open_sequence(str(data))
    poses = estimate_poses(sequence, PosesConfig(detect_loops=False), progress=False).odometry.poses
    np.save(out, np.asarray(poses))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--baseline", type=Path, help="another source tree to time alongside this one"
    )
    parser.add_argument(
        "--rounds", type=int, default=2, help="alternations of baseline and this tree"
    )
    parser.add_argument(
        "--blas-threads",
        type=int,
        nargs="+",
        default=[1],
        help="OMP_NUM_THREADS of the children, one set of rows each (0: unset)",
    )
    parser.add_argument("--data", type=Path, default=DATA)
    parser.add_argument("--poses", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args)
        return
    if not (args.data / "velodyne").is_dir():
        sys.exit(f"{args.data}: no velodyne/ folder (the real KITTI-360 scans); nothing to time")
    trees = ([("baseline", args.baseline)] if args.baseline else []) + [("this tree", ROOT)]
    with tempfile.TemporaryDirectory() as folder:
        args.poses = Path(folder) / "poses.npy"
        estimate(args.data, args.poses)
        results = {(t, name): [] for t in args.blas_threads for name, _ in trees}
        for _ in range(args.rounds):
            for threads in args.blas_threads:
                for name, tree in trees:
                    results[(threads, name)].append(run_tree(tree, args, threads))
    print(f"# {machine()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"# python benchmarks/bench_labeler.py {' '.join(sys.argv[1:])}")
    print(
        f"# {args.data}: window 8, stride 4, 1 torch thread; CPU s, min (median) over {args.rounds} processes"
    )
    print(
        "| OMP_NUM_THREADS | tree | windows | to the labeller | first window | later window | label loop | process |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for (threads, name), runs in results.items():

        def cell(values):
            values = sorted(values)
            return f"{values[0]:.3f} ({values[len(values) // 2]:.3f})"

        later = [w for run in runs for w in run["windows"][1:]]
        print(
            f"| {threads or 'unset'} | {name} | {len(runs[0]['windows'])} | {cell([r['ready'] for r in runs])} | "
            f"{cell([r['windows'][0] for r in runs])} | {cell(later)} | {cell([r['label'] for r in runs])} | "
            f"{cell([r['total'] for r in runs])} |"
        )


if __name__ == "__main__":
    main()
