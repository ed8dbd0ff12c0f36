"""build-many against a shell loop of ``staticmap build`` (issue 32): wall time for 8 drives.

Simulates N drives, then times, each as a fresh command line as a user runs it:
- the shell loop: ``for d in drives; do staticmap build $d --out loop/$d; done``;
- ``staticmap build-many`` on a local Ray instance (started and stopped by the command, so
  Ray's start-up is in its time), with 1, 2 and all cores' worth of drives at once
  (``--cpus-per-drive`` = cores, cores / 2, 1);
- the same with ``--processes`` (the pool used without Ray).
Ray's overhead per drive: at 1 drive at once, (wall - the start of the Ray instance - the
drives' own seconds inside their tasks) / N, i.e. the scheduling and the hand-over of each task;
the task's own seconds include the worker's first imports. Against the loop, what differs is one
fresh ``staticmap build`` process per drive (its imports each time) against Ray's reused workers.

    python benchmarks/bench_many.py [--drives 8] [--frames 10] [--labeler oracle]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-c", "from staticmap.cli import main; main()"]


def make_drives(root: Path, drives: int, frames: int, beams: int, columns: int) -> list[Path]:
    from staticmap.datasets import write_semantic_kitti
    from staticmap.simulation import SimulationConfig, simulate
    from staticmap.simulation.config import SensorConfig

    made = []
    for seed in range(drives):
        config = SimulationConfig(
            frames=frames, seed=100 + seed, sensor=SensorConfig(beams=beams, columns=columns)
        )
        path = root / f"drive{seed}"
        write_semantic_kitti(path, simulate(config), progress=False)
        made.append(path)
    return made


def timed(command: list[str]) -> float:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr[-2000:]}")
    return time.perf_counter() - start


def ray_start_seconds() -> float:
    """ray.init and shutdown of a local instance, alone."""
    code = "import ray; ray.init(include_dashboard=False, log_to_driver=False); ray.shutdown()"
    return timed([sys.executable, "-c", code])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drives", type=int, default=8)
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--beams", type=int, default=32)
    parser.add_argument("--columns", type=int, default=512)
    parser.add_argument("--labeler", default="oracle")
    parser.add_argument("--poses", default="ground-truth")
    parser.add_argument("--no-processes", action="store_true", help="Skip the --processes rows.")
    parser.add_argument(
        "--ray-overhead", action="store_true", help="Only Ray at 1 drive at once (no loop)."
    )
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    options = ["--labeler", args.labeler, "--poses", args.poses]
    print(machine())
    print(" ".join(["python", "benchmarks/bench_many.py", *sys.argv[1:]]))
    with tempfile.TemporaryDirectory(prefix="bench_many-") as folder:
        root = Path(folder)
        drives = make_drives(root / "drives", args.drives, args.frames, args.beams, args.columns)
        scans = args.drives * args.frames
        rows = []
        inside: dict[tuple[str, int], float] = {}
        loop = 0.0
        for drive in [] if args.ray_overhead else drives:
            loop += timed([*CLI, "build", str(drive), "--out", str(root / "loop" / drive.name)])
        if loop:
            rows.append(("shell loop", 1, loop, "for d in ...; staticmap build $d"))
        widths = [1] if args.ray_overhead else sorted({1, max(1, cores // 2), cores})
        backends = [("ray", [])]
        if not (args.no_processes or args.ray_overhead):
            backends.append(("processes", ["--processes"]))
        for backend, flag in backends:
            for at_once in widths:
                out = root / f"{backend}{at_once}"
                per = str(max(1, cores // at_once))
                command = [*CLI, "build-many", *map(str, drives), "--out", str(out)]
                command += ["--cpus-per-drive", per, *flag, *options]
                wall = timed(command)
                summary = json.loads((out / "summary.json").read_text())
                assert summary["built"] == args.drives, summary
                inside[(backend, at_once)] = sum(row["seconds"] for row in summary["rows"])
                shown = f"build-many --cpus-per-drive {per} {' '.join(flag)}".strip()
                rows.append((f"build-many, {backend}", at_once, wall, shown))
                shutil.rmtree(out)
        print(
            f"{args.drives} drives x {args.frames} scans ({args.beams} beams, {args.columns} "
            f"columns), {' '.join(options)}; {cores} cores"
        )
        print("| run | drives at once | wall [s] | scans/s | vs the loop | command |")
        print("| --- | ---: | ---: | ---: | ---: | --- |")
        for name, at_once, wall, shown in rows:
            print(
                f"| {name} | {at_once} | {wall:.1f} | {scans / wall:.2f} | "
                f"{loop / wall if loop else 0:.2f}x | `{shown}` |"
            )
        ray_one = next(wall for name, n, wall, _ in rows if name.endswith("ray") and n == 1)
        start = ray_start_seconds()
        tasks = inside[("ray", 1)]
        print(
            f"a local Ray instance's start and stop alone: {start:.1f} s (once per batch); at "
            f"1 drive at once the drives' own seconds inside their tasks add up to {tasks:.1f} "
            f"s, so Ray's overhead per drive is {(ray_one - start - tasks) / args.drives:.2f} "
            f"s (wall {ray_one:.1f} s)"
        )
        if loop:
            print(
                f"the loop: {loop / args.drives:.1f} s a drive, a fresh process's imports each time"
            )


if __name__ == "__main__":
    main()
