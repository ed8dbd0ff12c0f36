"""CPU seconds of the build's own core in integration (``add_scan``) and in the tail after the
free-space pass (the picture's panels, the maps and labels written), on the real KITTI-360 scans.

Each code tree runs in its own subprocess (``PYTHONPATH=<tree>``), alternately, on the same scans
and poses (``poses.txt`` of a build of that drive, ``--poses``), so a baseline archive and the
working tree are measured in the same run. Per tree and round: every scan's ``add_scan`` timed
with ``time.process_time`` (and its parts: the cap, the index, the guard, the store), then, after
one free-space pass, the tail as the build runs it with a labeler process (which draws the
picture): ``report_panels``, then ``write_maps`` and the label files (one pass in this code,
two in the former). The outputs of both trees are compared byte for byte. Min over the rounds. Run from the
repository root:

    python benchmarks/bench_integrate.py --poses <build>/poses.txt [--baseline /tmp/base] [--rounds 3]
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

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti360_drive"
# the parts of ``add_scan`` timed: label -> (attribute, method names, the first one it has)
PARTS = {
    "cap.keep": ("cap", ("keep",)),
    "index.insert": ("index", ("insert_numbered", "insert")),
    "guard.add_scan": ("guard", ("add_scan",)),
    "store.write": ("store", ("write",)),
}


def _timed(owner, name: str, totals: dict, label: str) -> None:
    """Wrap ``owner.name`` (a bound method) so that its CPU seconds add up in ``totals``."""
    method = getattr(owner, name)

    def wrapper(*args, **kwargs):
        start = time.process_time()
        try:
            return method(*args, **kwargs)
        finally:
            totals[label] = totals.get(label, 0.0) + time.process_time() - start

    setattr(owner, name, wrapper)


def child(args: argparse.Namespace) -> None:
    """Time integration and the tail in this process (the tree is whatever imports here)."""
    import numpy as np

    import staticmap
    from staticmap.datasets import open_sequence
    from staticmap.integrator import VoxelMapIntegrator
    from staticmap.io.kitti import read_kitti_poses
    from staticmap.pipeline import outputs
    from staticmap.pipeline.config import BuildConfig
    from staticmap.pipeline.report import report_panels

    sequence = open_sequence(str(args.data))
    poses = read_kitti_poses(args.poses)
    config = BuildConfig().integrator.for_pose_source("odometry")
    scans = [sequence[k] for k in range(len(sequence))]
    world = [scan.world_points(pose) for scan, pose in zip(scans, poses)]
    # log-odds drawn once (seeded): about 7 % of the points flagged, so MOS and the guard work
    rng = np.random.default_rng(0)
    zeros = [rng.normal(-3.0, 2.0, len(w)).astype(np.float32) for w in world]
    result: dict = {"tree": str(Path(staticmap.__file__).parents[1]), "rounds": []}
    for round_ in range(args.rounds):
        with tempfile.TemporaryDirectory(dir=args.work) as work:
            integrator = VoxelMapIntegrator(config, Path(work) / "scans", mos_threshold=0.0)
            parts: dict = {}
            for label, (owner, names) in PARTS.items():
                owner = getattr(integrator, owner)
                name = next(name for name in names if hasattr(owner, name))
                _timed(owner, name, parts, label)
            start = time.process_time()
            for scan, points, log_odds in zip(scans, world, zeros):
                integrator.add_scan(
                    scan.index,
                    points,
                    poses[scan.index][:3, 3],
                    log_odds,
                    scan.intensity,
                    None,
                    scan.timestamp,
                )
            parts["add_scan"] = time.process_time() - start
            if round_ == args.rounds - 1 or args.tail_every_round:
                integrator.integrate_free_space()
                out = Path(work) / "out"
                (out / "labels").mkdir(parents=True)
                start = time.process_time()
                streamed = integrator.streamed()
                panels = report_panels(streamed, poses, 200_000)
                parts["tail: picture panels"] = time.process_time() - start
                start = time.process_time()
                if hasattr(integrator, "labelled_chunks"):  # the maps and labels in one pass

                    def chunks(integrator=integrator, out=out):
                        for index, chunk, moving in integrator.labelled_chunks():
                            outputs.write_scan_labels(out, index, outputs.scan_label_ids(moving))
                            yield chunk

                    outputs.write_maps(out, streamed, ["run_id x"], chunks())
                else:  # the former stage: the maps, then the labels in a second pass
                    outputs.write_maps(out, streamed, ["run_id x"])
                    for index, moving in integrator.scan_labels():
                        outputs.write_scan_labels(out, index, outputs.scan_label_ids(moving))
                parts["tail: write (maps, labels)"] = time.process_time() - start
                parts["tail"] = sum(v for k, v in parts.items() if k.startswith("tail:"))
                del panels
                if args.keep is not None:  # what the tail wrote, for the parent's comparison
                    shutil.copytree(out, args.keep, dirs_exist_ok=True)
            result["rounds"].append(parts)
    print(json.dumps(result))


def run_tree(tree: Path, args: argparse.Namespace, keep: Path | None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", GLOG_minloglevel="2")
    command = [
        sys.executable,
        __file__,
        "--child",
        "--rounds",
        str(args.rounds),
        "--data",
        str(args.data),
        "--poses",
        str(args.poses),
        "--work",
        str(args.work),
    ]
    if keep is not None:
        command += ["--keep", str(keep)]
    if args.tail_every_round:
        command.append("--tail-every-round")
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--baseline", type=Path, help="another source tree to time alongside")
    parser.add_argument("--baseline-title", default="baseline")
    parser.add_argument("--poses", type=Path, required=True, help="poses.txt of a build")
    parser.add_argument("--data", type=Path, default=DATA)
    parser.add_argument("--rounds", type=int, default=3, help="rounds per process")
    parser.add_argument("--processes", type=int, default=2, help="processes per tree")
    parser.add_argument("--tail-every-round", action="store_true")
    parser.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()))
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--keep", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args)
        return
    trees = ([(args.baseline_title, args.baseline)] if args.baseline else []) + [
        ("this code", Path(__file__).resolve().parents[1])
    ]
    best: dict[str, dict[str, float]] = {title: {} for title, _ in trees}
    kept = Path(tempfile.mkdtemp(dir=args.work))
    for process in range(args.processes):
        for number, (title, tree) in enumerate(trees):
            keep = kept / str(number) if process == 0 else None
            rounds = run_tree(tree, args, keep)["rounds"]
            for parts in rounds:
                for key, value in parts.items():
                    best[title][key] = min(best[title].get(key, float("inf")), value)
            # a process's first round loads the compiled kernels (numba) and warms the caches
            first = "add_scan, a process's first round"
            best[title][first] = min(best[title].get(first, float("inf")), rounds[0]["add_scan"])
    print(f"machine: {machine()}")
    print(f"command: python benchmarks/bench_integrate.py {' '.join(sys.argv[1:])}")
    keys = [k for k in best[trees[-1][0]]]
    print("| CPU s (min) | " + " | ".join(title for title, _ in trees) + " |")
    print("|---|" + "---:|" * len(trees))
    for key in keys:
        print(
            f"| {key} | "
            + " | ".join(f"{best[t].get(key, float('nan')):.3f}" for t, _ in trees)
            + " |"
        )
    if len(trees) == 2:  # the tail's files of both trees, byte for byte
        files = sorted(p.relative_to(kept / "0") for p in (kept / "0").rglob("*") if p.is_file())
        differ = [
            str(f) for f in files if (kept / "0" / f).read_bytes() != (kept / "1" / f).read_bytes()
        ]
        same = len(files) == sum(1 for p in (kept / "1").rglob("*") if p.is_file())
        print(
            f"tail outputs ({len(files)} files: maps, labels): "
            + ("identical" if same and not differ else f"DIFFER: {differ or 'file lists'}")
        )
    shutil.rmtree(kept, ignore_errors=True)


if __name__ == "__main__":
    main()
