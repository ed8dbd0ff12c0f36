"""Dynamic-point removal side by side: raw accumulation, DUFOMap, dynamic-object-removal, staticmap.

Run: python benchmarks/compare_removal.py [--frames 60] [--columns 1024] [--out compare_out]
     [--methods raw dufomap ...] [--sequences seed31 ...] [--weights PATH] [--mos-stride K]
     [--picture docs/images/removal_aa_vs_speed.png] [--merge | --replot]

Every sequence is simulated once and written to disk; every method reads the same scans with
the same (ground-truth) poses, so the numbers compare the removal, not the odometry. Every
output map is scored by the same code (``staticmap.metrics.score_map``): each ground-truth point
is scored by its nearest output point within 0.05 m, as the DynamicMap benchmark does.

Each method runs in a fresh spawned process, so its peak memory (VmHWM, taken before the
scoring) is its own and not the largest one so far. Seconds per scan is the removal's own time
(integration, ray casting, segmentation); MOS network time is a separate column and odometry is
not run at all (ground-truth poses). DUFOMap runs with num_threads=1 because staticmap's numpy
integrator is single-threaded.

Prints a Markdown table with the machine and the command, writes the rows as JSON into --out
and the picture of AA against seconds per scan.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Callable

import numpy as np
from _common import machine
from _sequences import drive, ensure_sequence

from staticmap.pipeline.report import peak_memory_mb

logger = logging.getLogger(__name__)

# DUFOMap's paper parameters (resolution, d_s, d_p); its repo's main.py uses d_p = 2 by mistake.
DUFOMAP_PARAMS = (0.1, 0.2, 1)

# The sequences: realistic traffic mixes, not tuned for any method. name -> (title, settings).
SEQUENCES: dict[str, tuple[str, dict]] = {
    "seed31": ("seed 31, default traffic, 64 beams", {"seed": 31}),
    "seed32": (
        "seed 32, dense traffic, 64 beams",
        {"seed": 32, "moving_cars": 24, "pedestrians": 30, "cyclists": 10},
    ),
    "seed33": (
        "seed 33, slow movers, 64 beams",
        {
            "seed": 33,
            "speed": 4.0,
            "moving_cars": 3,
            "pedestrians": 32,
            "cyclists": 2,
            "stop_and_go": 0.8,
        },
    ),
    "seed34": ("seed 34, default traffic, 32 beams", {"seed": 34, "beams": 32}),
    # Sparse sensors on hilly streets, at 10 Hz and at 2 Hz (nuScenes' keyframe rate: 4 m
    # between scans); not in the default run.
    "vlp16-hilly-10hz": (
        "seed 35, VLP-16, hilly, 10 Hz",
        {"seed": 35, "beams": 16, "relief": 3.0, "rate_hz": 10.0},
    ),
    "vlp16-hilly-2hz": (
        "seed 35, VLP-16, hilly, 2 Hz",
        {"seed": 35, "beams": 16, "relief": 3.0, "rate_hz": 2.0},
    ),
    "hdl32-hilly-10hz": (
        "seed 36, HDL-32, hilly, 10 Hz",
        {"seed": 36, "beams": 32, "relief": 3.0, "rate_hz": 10.0},
    ),
    "hdl32-hilly-2hz": (
        "seed 36, HDL-32, hilly, 2 Hz",
        {"seed": 36, "beams": 32, "relief": 3.0, "rate_hz": 2.0},
    ),
}
DEFAULT_SEQUENCES = ["seed31", "seed32", "seed33", "seed34"]

# method name -> (row title, staticmap labeler, integrator settings); None for other tools.
# No scan is held out (holdout_every 0): the benchmark scores by labels, and every method here
# uses all the rays.
STATICMAP = {
    "staticmap-mambamos": (
        "staticmap, MambaMOS only",
        "mambamos",
        {"use_mos": True, "use_free_space": False, "holdout_every": 0},
    ),
    "staticmap-free-space": (
        "staticmap, free space only",
        "none",
        {"use_mos": False, "use_free_space": True, "holdout_every": 0},
    ),
    "staticmap-both": (
        "staticmap, MambaMOS + free space",
        "mambamos",
        {"use_mos": True, "use_free_space": True, "holdout_every": 0},
    ),
    "staticmap-both-no-guard": (
        "staticmap, MambaMOS + free space, no persistence guard",
        "mambamos",
        {"use_mos": True, "use_free_space": True, "holdout_every": 0, "guard": {"enabled": False}},
    ),
}
TITLES = {
    "raw": "raw accumulation",
    "dufomap": "DUFOMap (0.1, d_s 0.2, d_p 1, 1 thread)",
    "dor-fusion": "dynamic-object-removal fusion",
    "dor-range-scan-ratio": "dynamic-object-removal range ∩ scan_ratio",
    **{name: title for name, (title, _, _) in STATICMAP.items()},
}
METHODS = list(TITLES)


@dataclasses.dataclass
class Output:
    """What a method hands to the scoring: its map and its own timings."""

    points: np.ndarray  # (M, 3) the cleaned map, world frame
    removal_seconds: float  # integration / ray casting / segmentation, all scans
    mos_seconds: float | None = None  # the MOS network, all scans (None: no network)


def load(folder: Path):
    """The sequence at ``folder`` and its ground-truth poses."""
    from staticmap.datasets import open_sequence

    sequence = open_sequence(folder)
    return sequence, np.asarray(sequence.poses, np.float64)


def world_scans(sequence, poses: np.ndarray):
    """(world points float64, sensor origin) of every scan, read from disk one at a time."""
    from staticmap.scan import world_scans

    for k, (_, world) in enumerate(world_scans(sequence, poses)):
        yield world.astype(np.float64), poses[k][:3, 3].copy()


def run_raw(folder: Path, options: dict) -> Output:
    sequence, poses = load(folder)
    start = time.perf_counter()
    points = np.concatenate([p for p, _ in world_scans(sequence, poses)])
    return Output(points, time.perf_counter() - start)


def run_dufomap(folder: Path, options: dict) -> Output:
    """Insert every scan, propagate once, then keep each scan's points outside void space."""
    from dufomap import dufomap

    sequence, poses = load(folder)
    start = time.perf_counter()
    mapper = dufomap(*DUFOMAP_PARAMS, num_threads=1)
    for k, (points, _) in enumerate(world_scans(sequence, poses)):
        mapper.run(points, poses[k], cloud_transform=False)  # points already in the world frame
    mapper.oncePropagateCluster(if_propagate=True, if_cluster=False)
    kept = []
    for k, (points, _) in enumerate(world_scans(sequence, poses)):
        dynamic = mapper.segment(points, poses[k], cloud_transform=False)
        kept.append(points[dynamic == 0])
    # outputMap() is not used: it writes a PCD into the working directory.
    return Output(np.concatenate(kept), time.perf_counter() - start)


def run_dor(folder: Path, options: dict) -> Output:
    """dynamic-object-removal's multi-scan map cleaners, with the settings its CLI documents."""
    import dynamic_object_removal as dor

    sequence, poses = load(folder)
    start = time.perf_counter()
    scans = list(world_scans(sequence, poses))
    map_points = np.concatenate([p for p, _ in scans])
    if options["mode"] == "fusion":
        # API defaults = the CLI's long-map preset; workers=1 like every other method here.
        _, keep = dor.clean_map_by_fusion(map_points, scans, workers=1)
    else:
        # The CLI's range_scan_ratio defaults (its documented mode for sparse 32-beam maps):
        # a 2.5 deg range image, >= 3 see-through votes, <= 5 surface hits; only points both
        # channels call dynamic are removed.
        _, keep_range = dor.clean_map_by_visibility(
            map_points,
            scans,
            h_res_deg=2.5,
            v_res_deg=2.5,
            range_margin=dor.DEFAULT_RANGE_MARGIN,
            min_see_through=3,
            max_surface_hits=5,
        )
        _, keep_ratio = dor.clean_map_by_scan_ratio(map_points, scans)
        keep = keep_range | keep_ratio
    return Output(map_points[keep], time.perf_counter() - start)


class _WithoutLabels:
    """A sequence whose scans hide their labels, so the build does not score itself and the
    benchmark scores every method's map with the same code (and outside the memory peak)."""

    has_labels = False

    def __init__(self, sequence):
        self.sequence = sequence
        self.format, self.path, self.poses = sequence.format, sequence.path, sequence.poses

    def __len__(self) -> int:
        return len(self.sequence)

    def __getitem__(self, index: int):
        return dataclasses.replace(self.sequence[index], labels=None)


def run_staticmap(folder: Path, options: dict) -> Output:
    from staticmap.config import load_config
    from staticmap.io.ply import read_ply
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig

    _, labeler, integrator = STATICMAP[options["method"]]
    sequence, _ = load(folder)
    # ``--config``: a build config YAML under the method's own settings (an ablation)
    config = load_config(
        BuildConfig,
        options.get("config"),
        **{
            "labeler": {
                "name": labeler,
                "weights": options.get("weights"),
                **({} if options.get("stride") is None else {"stride": options["stride"]}),
            },
            "poses": {"source": "ground-truth"},
            "integrator": integrator,
            "output": {"picture": False, "labels": False},
        },
    )
    with tempfile.TemporaryDirectory(prefix="compare-removal-") as out:
        report = build_static_map(_WithoutLabels(sequence), config, out, progress=False)
        columns = read_ply(Path(out) / "static_map.ply")
    seconds = report["seconds"]
    points = np.stack([columns["x"], columns["y"], columns["z"]], axis=1)
    removal = seconds.get("integrate", 0.0) + seconds.get("free space", 0.0)
    return Output(points, removal, seconds.get("label") if labeler == "mambamos" else None)


RUNNERS: dict[str, Callable[[Path, dict], Output]] = {
    "raw": run_raw,
    "dufomap": run_dufomap,
    "dor-fusion": run_dor,
    "dor-range-scan-ratio": run_dor,
    **{name: run_staticmap for name in STATICMAP},
}


def evaluate(
    method: str,
    folder: str | Path,
    weights: str | None = None,
    stride: int | None = None,
    config: str | None = None,
) -> dict:
    """Run one method on the sequence at ``folder`` and score its map: one table row
    (``stride``: the MambaMOS window stride of the staticmap rows; None: the default)."""
    from staticmap.metrics import ground_truth_chunks, score_map

    folder = Path(folder)
    options = {
        "method": method,
        "weights": weights,
        "stride": stride,
        "config": config,
        "mode": "fusion" if method == "dor-fusion" else "range_scan_ratio",
    }
    output = RUNNERS[method](folder, options)
    peak = peak_memory_mb()  # before the scoring's k-d tree, which every method would share
    sequence, poses = load(folder)
    scores = score_map(output.points, ground_truth_chunks(sequence, poses))
    frames = len(sequence)
    return {
        "method": method,
        "frames": frames,
        "output_points": int(len(output.points)),
        **{k: round(getattr(scores, k), 3) for k in ("SA", "DA", "AA", "HA")},
        "static_points": scores.static_points,
        "dynamic_points": scores.dynamic_points,
        "ghosts_before": scores.ghosts_before,
        "ghosts_after": scores.ghosts_after,
        "static_lost": scores.static_points - scores.static_kept,
        "seconds_per_scan": output.removal_seconds / frames,
        "mos_seconds_per_scan": (
            None if output.mos_seconds is None else output.mos_seconds / frames
        ),
        "peak_memory_mb": round(peak, 1),
    }


def baseline_memory_mb() -> float:
    """Peak memory of a spawned process that only imports what every method imports."""
    import staticmap.datasets  # noqa: F401
    import staticmap.metrics  # noqa: F401

    return round(peak_memory_mb(), 1)


def isolated(function: Callable, *args):
    """``function(*args)`` in a fresh spawned process: its own memory peak, no leftovers."""
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        return pool.submit(function, *args).result()


def mambamos_available(weights: str | None) -> str | None:
    """None when MambaMOS rows can run, else why not."""
    if weights is not None:
        return None if Path(weights).exists() else f"--weights {weights} does not exist"
    from mambamos.weights import DEFAULT_WEIGHTS, shipped_names

    if DEFAULT_WEIGHTS in shipped_names():
        return None
    return f"MambaMOS rows skipped: mambamos/weights/{DEFAULT_WEIGHTS}.pt is missing (or pass --weights)"


def _cell(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def table(rows: list[dict]) -> str:
    lines = [
        "| sequence | method | SA | DA | AA | HA | ghosts before | ghosts after | static lost "
        "| output points | s/scan | MOS s/scan | peak MB |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['sequence']} | {TITLES[r['method']]} | {r['SA']:.2f} | {r['DA']:.2f} "
            f"| {r['AA']:.2f} | {r['HA']:.2f} | {r['ghosts_before']:,} | {r['ghosts_after']:,} "
            f"| {r['static_lost']:,} | {r['output_points']:,} | {r['seconds_per_scan']:.3f} "
            f"| {_cell(r['mos_seconds_per_scan'], '.3f')} | {r['peak_memory_mb']:.0f} |"
        )
    return "\n".join(lines)


MARKERS = {
    "raw": "x",
    "dufomap": "s",
    "dor-fusion": "^",
    "dor-range-scan-ratio": "v",
    "staticmap-mambamos": "P",
    "staticmap-free-space": "o",
    "staticmap-both": "*",
    "staticmap-both-no-guard": "X",
}


def plot(rows: list[dict], path: Path) -> None:
    """AA against seconds per scan: one panel per sequence, one marker per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sequences = list(dict.fromkeys(r["sequence"] for r in rows))
    cols = min(2, len(sequences))
    nrows = -(-len(sequences) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(6 * cols, 4.2 * nrows), squeeze=False)
    colours = {m: f"C{k}" for k, m in enumerate(METHODS)}
    for ax, name in zip(axes.ravel(), sequences):
        for r in (r for r in rows if r["sequence"] == name):
            # Raw accumulation takes ~0 s; clip so the log axis can show it.
            ax.scatter(
                max(r["seconds_per_scan"], 1e-3),
                r["AA"],
                marker=MARKERS[r["method"]],
                s=90,
                color=colours[r["method"]],
                label=TITLES[r["method"]],
            )
        ax.set_xscale("log")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("seconds per scan (removal only, 1 thread)")
        ax.set_ylabel("AA %")
        ax.set_ylim(-3, 103)  # the same scale in every panel
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes.ravel()[len(sequences) :]:
        ax.axis("off")
    handles = {h.get_label(): h for ax in axes.ravel() for h in ax.collections}
    fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=3, fontsize=8)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def skip_mambamos(methods: list[str], weights: str | None) -> tuple[list[str], list[str]]:
    """The methods that can run, and notes on the ones left out."""
    uses_mos = [m for m in methods if STATICMAP.get(m, (None, None))[1] == "mambamos"]
    reason = mambamos_available(weights) if uses_mos else None
    if reason is None:
        return methods, []
    return [m for m in methods if m not in uses_mos], [reason]


def previous_rows(path: Path, frames: int) -> list[dict]:
    """Rows of an earlier run with the same frame count (for --merge / --replot)."""
    if not path.exists():
        return []
    return [r for r in json.loads(path.read_text()) if r["frames"] == frames]


def run_all(args, methods: list[str], rows: list[dict]) -> list[dict]:
    """Run ``methods`` on every sequence; a new row replaces an old one of the same pair."""
    for name in args.sequences if methods else []:
        title, settings = SEQUENCES[name]
        if args.motion_labels:  # standing agents static while they stand, as nuScenes labels
            settings = {**settings, "stopped_static": True}
        folder = ensure_sequence(
            args.out / name, drive(args.frames, columns=args.columns, **settings)
        )
        for method in methods:
            row = {
                "sequence": title,
                **isolated(
                    evaluate, method, str(folder), args.weights, args.mos_stride, args.config
                ),
            }
            rows = [r for r in rows if (r["sequence"], r["method"]) != (title, method)] + [row]
            print(
                f"  {title}: {TITLES[method]} done, AA {row['AA']:.2f}, "
                f"{row['seconds_per_scan']:.3f} s/scan",
                file=sys.stderr,
                flush=True,
            )
    order = {title: k for k, (title, _) in enumerate(SEQUENCES.values())}
    return sorted(rows, key=lambda r: (order.get(r["sequence"], 99), METHODS.index(r["method"])))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--columns", type=int, default=1024)
    parser.add_argument(
        "--sequences", nargs="+", choices=list(SEQUENCES), default=DEFAULT_SEQUENCES
    )
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=METHODS)
    parser.add_argument("--weights", help="MambaMOS checkpoint (default: the shipped weights)")
    parser.add_argument(
        "--mos-stride",
        type=int,
        default=None,
        help="MambaMOS window stride of the staticmap rows (labeler.stride; default: the build's)",
    )
    parser.add_argument(
        "--config", help="a build config YAML for the staticmap rows (under their own settings)"
    )
    parser.add_argument(
        "--motion-labels",
        action="store_true",
        help="label each agent by its motion at each scan (traffic.stopped_static: static while "
        "it stands, as nuScenes and SemanticKITTI label); default: moving for the whole drive "
        "if it moves at all (the figures of docs/benchmarks.md). Use its own --out",
    )
    parser.add_argument("--out", type=Path, default=Path("compare_out"))
    parser.add_argument("--picture", type=Path, default=Path("docs/images/removal_aa_vs_speed.png"))
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the other rows of the last run in --out (e.g. add MambaMOS rows)",
    )
    parser.add_argument(
        "--replot",
        action="store_true",
        help="run nothing: print the table and draw the picture of the last run",
    )
    args = parser.parse_args()
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"  # inherited by the spawned methods: one thread each, like DUFOMap's
    results = args.out / "compare_removal.json"
    rows = previous_rows(results, args.frames) if args.merge or args.replot else []
    methods, notes = skip_mambamos([] if args.replot else list(args.methods), args.weights)
    print(f"machine: {machine()}")
    print("command: python " + " ".join(sys.argv))
    for note in notes:
        print(f"note: {note}")
    if args.mos_stride is not None:
        print(f"note: MambaMOS window stride {args.mos_stride} (labeler.stride)")
    if methods:
        print(
            f"note: process baseline (imports only) {isolated(baseline_memory_mb):.0f} MB of peak"
        )
    started = time.perf_counter()
    rows = run_all(args, methods, rows)
    print()
    print(table(rows))
    print()
    print(f"total wall time: {(time.perf_counter() - started) / 60:.1f} min")
    args.out.mkdir(parents=True, exist_ok=True)
    results.write_text(json.dumps(rows, indent=2) + "\n")
    plot(rows, args.picture)
    print(f"picture: {args.picture}")


if __name__ == "__main__":
    main()
