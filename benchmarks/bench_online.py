"""The online mapper against the batch build on the same scans, in one run.

Run: python benchmarks/bench_online.py [--kitti360 PATH] [--sequences PATH ...]
     [--sim-frames N] [--sim-seed S]
     [--stride K] [--snapshot-every N] [--no-batch] [--work DIR] [--json FILE]

Per sequence (the shared KITTI-360 scans, and a simulated 64-beam drive when ``--sim-frames``
is given): the scans go through ``staticmap.OnlineMapper`` as fast as it takes them (the rate
of ``staticmap stream --rate 0``), with a ``static_map.ply`` snapshot every ``--snapshot-every``
scans (``pipeline.stream.write_snapshot``, the command's own); then ``close()`` and ``save()``.
Measured: per-scan latency of ``add`` (p50, p95, max; all scans, and the steady ones after the
first 10, which pay model loading and the kernels' first calls), scans per second (the loop
with snapshots; steady), the resident memory of the process and its children (the sensor and network processes) after every scan (at a quarter, half, three
quarters and the end, and its slope over the second half in MB a scan), close + save seconds.
The mapper is built and ``ready()`` waited for (the network's process loads its weights, as
before a live drive) before the first scan; those seconds are ``ready_s``, not in the table.
Then ``staticmap build`` on the same scans (its default config, a worker process for MambaMOS)
for its scans per second. With ground-truth labels (the simulated drive): moving IoU of the
causal labels (each scan's from the window that settled it) and of both maps' final per-point
decisions (labels/), and SA / DA / AA of both maps. Prints a Markdown table with the machine
and the command.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, tree_resident_mb  # noqa: E402

WARM = 10  # scans that pay loading and first calls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kitti360", default="../shared/data/kitti360_drive")
    parser.add_argument(
        "--sequences", nargs="*", default=[], help="more sequences (labelled ones are scored)"
    )
    parser.add_argument("--sim-frames", type=int, default=0)
    parser.add_argument("--sim-seed", type=int, default=41)
    parser.add_argument(
        "--stride", type=int, default=None, help="labeler.stride (default: the online one, 8)"
    )
    parser.add_argument("--snapshot-every", type=int, default=50)
    parser.add_argument("--refresh", type=int, default=None, help="online.refresh")
    parser.add_argument(
        "--ray-stride", type=int, default=None, help="online.ray_stride (the casts as scans come)"
    )
    parser.add_argument(
        "--no-sensor-process",
        action="store_true",
        help="online.sensor_process off: odometry and ground in the mapper's process",
    )
    parser.add_argument(
        "--given-poses",
        action="store_true",
        help="add(pose=...) with the sequence's poses (no KISS-ICP; the batch build too)",
    )
    parser.add_argument("--no-batch", action="store_true")
    parser.add_argument("--work", default=None)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    import staticmap

    work = Path(args.work or tempfile.mkdtemp(prefix="bench_online_"))
    rows = {}
    sequences = []
    if args.kitti360 and Path(args.kitti360).exists():
        sequences.append(("kitti360", staticmap.open_sequence(args.kitti360)))
    if args.sim_frames:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from _sequences import drive, ensure_sequence

        config = drive(args.sim_frames, args.sim_seed, beams=64, columns=1024)
        folder = ensure_sequence(work / f"sim{args.sim_seed}_{args.sim_frames}", config)
        sequences.append((f"sim64 seed {args.sim_seed}", staticmap.open_sequence(folder)))
    for path in args.sequences:
        sequences.append((Path(path).name, staticmap.open_sequence(path)))
    for name, sequence in sequences:
        rows[name] = online_row(sequence, work / f"{name.replace(' ', '_')}_online", args)
        if not args.no_batch:
            rows[name]["batch"] = batch_row(
                sequence, work / f"{name.replace(' ', '_')}_batch", args.given_poses
            )
            if sequence.has_labels:
                rows[name]["batch"]["final_iou"] = labels_iou(
                    sequence, work / f"{name.replace(' ', '_')}_batch" / "labels"
                )
    print(table(rows, args))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    if args.work is None:
        shutil.rmtree(work, ignore_errors=True)


def online_row(sequence, out: Path, args) -> dict:
    from staticmap.pipeline.online import OnlineMapper
    from staticmap.pipeline.online_config import OnlineConfig
    from staticmap.pipeline.stream import write_snapshot

    shutil.rmtree(out, ignore_errors=True)
    snapshots = out.with_name(out.name + "_snapshots")
    shutil.rmtree(snapshots, ignore_errors=True)
    snapshots.mkdir(parents=True)
    config = OnlineConfig()
    if args.stride is not None:
        config.labeler.stride = args.stride
    if args.refresh is not None:
        config.online.refresh = args.refresh
    if args.ray_stride is not None:
        config.online.ray_stride = args.ray_stride
    config.online.sensor_process = not args.no_sensor_process
    mapper = OnlineMapper(config)
    ready_s = time.perf_counter()
    mapper.ready()  # the network's process loads its weights before the first scan, as live
    ready_s = time.perf_counter() - ready_s
    rss, causal = [], {}
    start = time.perf_counter()
    for position in range(len(sequence)):
        scan = sequence[position]
        if position == WARM:
            steady_start = time.perf_counter()
        result = mapper.add(
            scan.points,
            timestamp=scan.timestamp,
            intensity=scan.intensity,
            pose=scan.pose if args.given_poses else None,
            labels=scan.labels,
        )
        causal.update(result.labels)
        if (position + 1) % args.snapshot_every == 0:
            write_snapshot(mapper, snapshots)
        rss.append(tree_resident_mb())
        if (position + 1) % 50 == 0:  # partial figures, should the run be stopped
            recent = np.asarray(mapper.seconds[-50:])
            print(
                f"{position + 1} scans: {(position + 1) / (time.perf_counter() - start):.2f} "
                f"scans/s, last 50 p50 {np.median(recent):.2f} p95 "
                f"{np.percentile(recent, 95):.2f} s, RSS {rss[-1]:.0f} MB",
                file=sys.stderr,
                flush=True,
            )
    loop = time.perf_counter() - start
    steady = time.perf_counter() - steady_start if len(sequence) > WARM else float("nan")
    begin = time.perf_counter()
    mapper.close()
    report = mapper.save(out, overwrite=True)
    closing = time.perf_counter() - begin
    seconds = np.asarray(mapper.seconds)
    n = len(seconds)
    half = rss[n // 2 :]
    row = {
        "scans": n,
        "scans_per_s": n / loop,
        "steady_scans_per_s": (n - WARM) / steady if n > WARM else None,
        "p50": float(np.percentile(seconds, 50)),
        "p95": float(np.percentile(seconds, 95)),
        "max": float(seconds.max()),
        "steady_p95": float(np.percentile(seconds[WARM:], 95)) if n > WARM else None,
        "rss_mb": [round(rss[int(q * (n - 1))], 1) for q in (0.25, 0.5, 0.75, 1.0)],
        "rss_slope_mb_per_scan": float(np.polyfit(np.arange(len(half)), half, 1)[0])
        if len(half) > 2
        else None,
        "close_save_s": closing,
        "ready_s": ready_s,
        "windows": mapper.causal.predicted,
        "free_space_rebuilds": mapper.space.rebuilds,
        "tracked_voxels_end": mapper.space.tracked,
        "static_points": report["static_points"],
        "seconds": [round(float(v), 3) for v in seconds],
        "rss_series_mb": [round(v, 1) for v in rss],
        "raw_points": report["raw_points"],
    }
    for key in ("SA", "DA", "AA"):
        if key in report:
            row[key] = report[key]
    if sequence.has_labels:
        row["causal_iou"] = causal_iou(sequence, causal)
        row["final_iou"] = labels_iou(sequence, out / "labels")
    mapper.cleanup()
    return row


def batch_row(sequence, out: Path, given_poses: bool = False) -> dict:
    from staticmap import BuildConfig, build_static_map

    shutil.rmtree(out, ignore_errors=True)
    config = BuildConfig(poses={"source": "ground-truth"}) if given_poses else BuildConfig()
    start = time.perf_counter()
    report = build_static_map(sequence, config, out, progress=False)
    wall = time.perf_counter() - start
    row = {"scans_per_s": len(sequence) / wall, "wall_s": wall}
    row.update(
        {k: report[k] for k in ("SA", "DA", "AA", "static_points", "raw_points") if k in report}
    )
    return row


def _iou(pairs) -> float:
    hit = union = 0
    for predicted, truth in pairs:
        hit += int((predicted & truth).sum())
        union += int((predicted | truth).sum())
    return 100.0 * hit / union if union else float("nan")


def causal_iou(sequence, causal: dict) -> float:
    """Moving IoU of the online labels as they came (by the network's window) against truth."""
    from mambamos.labels import is_moving

    return _iou((causal[k], is_moving(sequence[k].labels)) for k in sorted(causal))


def labels_iou(sequence, folder: Path) -> float:
    """Moving IoU of a run's labels/ (its map's final per-point decision) against truth."""
    from mambamos.labels import MOVING_ID, is_moving

    pairs = []
    for k in range(len(sequence)):
        scan = sequence[k]
        saved = np.fromfile(folder / f"{k:06d}.label", np.uint32)
        saved = saved if scan.kept is None or len(saved) == len(scan.points) else saved[scan.kept]
        pairs.append((saved == MOVING_ID, is_moving(scan.labels)))
    return _iou(pairs)


def _f(value, digits=2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def table(rows: dict, args) -> str:
    lines = [
        f"machine: {machine()}",
        f"command: python benchmarks/bench_online.py {' '.join(sys.argv[1:])}",
        "",
        "| sequence | scans | online scans/s (steady) | latency p50 / p95 / max s (steady p95) "
        "| RSS MB at 1/4, 1/2, 3/4, end | RSS slope MB/scan | close+save s | batch scans/s "
        "| AA online / batch | IoU causal / online map / batch map |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, row in rows.items():
        batch = row.get("batch", {})
        lines.append(
            f"| {name} | {row['scans']} | {_f(row['scans_per_s'])} ({_f(row['steady_scans_per_s'])}) "
            f"| {_f(row['p50'])} / {_f(row['p95'])} / {_f(row['max'])} ({_f(row['steady_p95'])}) "
            f"| {', '.join(f'{v:.0f}' for v in row['rss_mb'])} | {_f(row['rss_slope_mb_per_scan'], 3)} "
            f"| {_f(row['close_save_s'], 1)} | {_f(batch.get('scans_per_s'))} "
            f"| {_f(row.get('AA'), 1)} / {_f(batch.get('AA'), 1)} "
            f"| {_f(row.get('causal_iou'), 1)} / {_f(row.get('final_iou'), 1)} / "
            f"{_f(batch.get('final_iou'), 1)} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
