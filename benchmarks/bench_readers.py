"""Read speed of the ROS bag readers (ROS 1 .bag, ROS 2 sqlite3 and MCAP) against the KITTI
.bin reader, on the same scans.

The scans are the 30 real KITTI-360 scans in shared/data (about 117,000 points each) when they
are there, else simulated 64-beam scans. They are written once per format into a temporary
folder (PointCloud2 x, y, z, intensity and Ouster-style ``t`` times), then timed: opening
(the bags read the topic once for the header stamps), reading every scan in order, and
reading them in a shuffled order (random access: a bag seeks by log time). Best of
``--repeats``.

Run:  python benchmarks/bench_readers.py [--repeats 3] [--frames 30]
Prints a markdown table with the machine and the command.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

# Benchmark the checkout this script lives in, not whichever staticmap is installed.
from _common import machine  # noqa: E402

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "kitti360_drive" / "velodyne"


def source_scans(frames: int):
    from staticmap.datasets import open_sequence
    from staticmap.scan import Scan

    if REAL.is_dir():
        sequence, what = open_sequence(REAL), f"{frames} real KITTI-360 scans"
    else:
        from staticmap.simulation import SimulationConfig, simulate

        sequence, what = simulate(SimulationConfig(frames=frames)), f"{frames} simulated scans"
    scans = []
    for k in range(min(frames, len(sequence))):
        scan = sequence[k]
        azimuth = np.arctan2(scan.points[:, 1], scan.points[:, 0])
        scans.append(
            Scan(
                points=scan.points,
                index=k,
                timestamp=0.1 * k,
                intensity=scan.intensity,
                times=(azimuth + np.pi) / (2 * np.pi) * 0.1,
            )
        )
    return scans, what


def best(repeats: int, run) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--frames", type=int, default=30)
    args = parser.parse_args()
    from staticmap.datasets import open_sequence, write_rosbag, write_semantic_kitti

    scans, what = source_scans(args.frames)
    order = np.random.default_rng(0).permutation(len(scans))
    rows = []
    with tempfile.TemporaryDirectory() as work:
        paths = {
            "KITTI .bin (SemanticKITTI layout)": write_semantic_kitti(
                Path(work) / "kitti", scans, progress=False
            )
        }
        for kind, name in (("ros1", "drive.bag"), ("sqlite3", "sqlite3"), ("mcap", "mcap")):
            paths[f"rosbag {kind}"] = write_rosbag(
                Path(work) / name, scans, kind=kind, time_field="t"
            )
        for label, path in paths.items():
            # Each lambda is timed at once, inside this iteration.
            opened = best(args.repeats, lambda: open_sequence(path))  # noqa: B023
            sequence = open_sequence(path)
            in_order = best(args.repeats, lambda: [len(s) for s in sequence])  # noqa: B023
            shuffled = best(args.repeats, lambda: [len(sequence[int(i)]) for i in order])  # noqa: B023
            size = (
                sum(f.stat().st_size for f in Path(path).rglob("*"))
                if Path(path).is_dir()
                else Path(path).stat().st_size
            )
            rows.append(
                (
                    label,
                    size / 1e6,
                    opened,
                    1e3 * in_order / len(scans),
                    1e3 * shuffled / len(scans),
                )
            )
    print(
        f"Reading {what} ({np.mean([len(s) for s in scans]):,.0f} points each), "
        f"best of {args.repeats}.\n"
    )
    print("| format | size [MB] | open [s] | in order [ms/scan] | shuffled [ms/scan] |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for label, size, opened, in_order, shuffled in rows:
        print(f"| {label} | {size:.1f} | {opened:.3f} | {in_order:.1f} | {shuffled:.1f} |")
    print(f"\nMachine: {machine()}")
    print(
        f"Command: python benchmarks/bench_readers.py --repeats {args.repeats} "
        f"--frames {args.frames}"
    )


if __name__ == "__main__":
    main()
