"""Static-map quality and speed on simulated sequences: the ablation table of docs/benchmarks.md.

Run: python benchmarks/bench_static_map.py [--frames 100] [--beams 32] [--columns 1024]
     [--seeds 11 12] [--out bench_out]
Rows per seed: raw accumulation; free-space evidence only (labeler none, with the d_p / d_s
variants); MOS evidence only and both, with ground-truth labels (the oracle: the integrator's
own losses) and with MambaMOS (the shipped default weights). Ground-truth poses throughout, so
the numbers measure the labels and the integrator, not the odometry. Prints a Markdown
table with the machine and the command.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import sys
import time
from pathlib import Path

from _sequences import drive, ensure_sequence  # noqa: E402

from staticmap.datasets import open_sequence
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig

OFF, FREE, MOS, BOTH = (
    {"use_mos": m, "use_free_space": f}
    for m, f in ((False, False), (False, True), (True, False), (True, True))
)
# row name -> (labeler, integrator settings)
ROWS = {
    "raw accumulation": ("none", OFF),
    "free space only": ("none", FREE),
    "free space only, d_p = 0 (no dilation)": ("none", {**FREE, "pose_error": 0}),
    "free space only, d_s = 0 (no hit margin)": ("none", {**FREE, "sensor_noise": 0.0}),
    "MOS only (oracle labels)": ("oracle", MOS),
    "MOS + free space (oracle labels)": ("oracle", BOTH),
    "MOS only (MambaMOS)": ("mambamos", MOS),
    "MOS + free space (MambaMOS)": ("mambamos", BOTH),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--beams", type=int, default=32)
    parser.add_argument("--columns", type=int, default=1024)
    parser.add_argument("--seeds", type=int, nargs="+", default=[11])
    parser.add_argument("--out", type=Path, default=Path("bench_out"))
    args = parser.parse_args()

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}"
    )
    print("command: python " + " ".join(sys.argv))
    print()
    print(
        "| seed | row | frames | raw points | ghosts before | ghosts after | static lost | SA | DA "
        "| AA | HA | free space s/scan | total s | peak MB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        folder = ensure_sequence(
            args.out / f"sim_seed{seed}", drive(args.frames, seed, args.beams, args.columns)
        )
        sequence = open_sequence(folder)
        for name, (labeler, integrator) in ROWS.items():
            settings = BuildConfig.model_validate(
                {
                    "labeler": {"name": labeler},
                    "poses": {"source": "ground-truth"},
                    "integrator": integrator,
                    "output": {"picture": False, "labels": False},
                }
            )
            start = time.perf_counter()
            r = build_static_map(
                sequence,
                settings,
                args.out / f"seed{seed}" / re.sub("[^a-z0-9]+", "-", name.lower()),
                progress=False,
            )
            total = time.perf_counter() - start
            per_scan = r["seconds"].get("free space", 0.0) / r["frames"]
            gt = r["ground_truth"]
            lost = gt["static_points"] - gt["static_kept"]
            print(
                f"| {seed} | {name} | {r['frames']} | {r['raw_points']:,} | "
                f"{r['ghosts_before']:,} | {r['ghosts_after']:,} | {lost:,} | {r['SA']:.3f} | "
                f"{r['DA']:.2f} | {r['AA']:.2f} | {r['HA']:.2f} | {per_scan:.3f} | "
                f"{total:.1f} | {r['peak_memory_mb']:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
