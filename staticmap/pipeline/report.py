"""The ghost report: report.json, the printed table and report.png.

Without labels nothing the removal used can count what it left: the removal's own free-space
test would find 0 ghosts after by construction. The label-free figures are instead: the removed
points by the evidence that removed them, the points the persistence guard kept against MOS,
and the kept points that held-out scans (whose rays the removal never used) see through.
"""

from __future__ import annotations

import resource
import sys
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from mambamos.files.atomic import write_json
from staticmap.integrator.result import (
    HELD_OUT_SOURCE,
    MapResult,
    StreamedMap,
    counted_chunks,
    map_chunks,
    map_counts,
    map_sizes,
)
from staticmap.metrics import GhostScores
from staticmap.pipeline.files import FILES

ROWS = [
    ("frames", "frames"),
    ("raw_points", "raw map points"),
    ("static_points", "static map points"),
    ("removed_points", "removed points"),
    ("removed_by_mos_only", "removed by MOS only"),
    ("removed_by_free_space_only", "removed by free space only"),
    ("removed_by_both", "removed by MOS and free space"),
    ("guard_kept_against_mos", "kept by the guard against MOS"),
    ("ego_returns_cropped", "ego returns cropped"),
    ("held_out_scans", "held-out scans"),
    ("held_out_ghosts_before", "held-out rays see through, raw"),
    ("held_out_ghosts_after", "held-out rays see through, kept"),
    ("ghosts_before", "ghost points before"),
    ("ghosts_after", "ghost points after"),
    ("SA", "SA (static kept) %"),
    ("DA", "DA (dynamic removed) %"),
    ("AA", "AA %"),
    ("HA", "HA %"),
]


def peak_memory_mb() -> float:
    """This process's peak resident memory in MB.

    On Linux ru_maxrss survives exec, so a spawned process (the labeler's, a benchmark's fresh
    process) would report at least its parent's peak; VmHWM belongs to its own address space.
    """
    status = Path("/proc/self/status")
    if status.exists():
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / (1024 * 1024) if sys.platform == "darwin" else rss / 1024


def make_report(
    result: MapResult | StreamedMap,
    frames: int,
    scores: GhostScores | None,
    times: dict[str, float],
    **facts,
) -> dict:
    """The report dict. Ghosts by ground truth where labels exist, else estimated by the rays of
    the held-out scans (None where no scan was held out). A streamed map is counted scan by
    scan, in one pass."""
    report = {"frames": frames, **map_counts(result)}
    if scores is not None:
        report.update(
            ghosts_before=scores.ghosts_before,
            ghosts_after=scores.ghosts_after,
            ghost_source="ground-truth labels",
            **{k: round(getattr(scores, k), 3) for k in ("SA", "DA", "AA", "HA")},
            ground_truth=scores.as_dict(),
        )
    else:
        report.update(
            ghosts_before=report["held_out_ghosts_before"],
            ghosts_after=report["held_out_ghosts_after"],
            ghost_source=HELD_OUT_SOURCE
            if report["held_out_ghosts_before"] is not None
            else "none (no labels, no held-out scans: integrator.holdout_every)",
        )
    report.update(
        voxels=result.voxels,
        **facts,
        seconds={k: round(v, 3) for k, v in times.items()},
        peak_memory_mb=round(peak_memory_mb(), 1),
    )
    return report


def write_report(out: Path, report: dict) -> None:
    write_json(out / FILES["report"], report)


def format_table(reports: dict[str, dict]) -> str:
    """A plain-text table: one column per report (e.g. raw vs clean, or one per labeler)."""
    names = list(reports)
    lines = [["", *names]]
    for key, title in ROWS:
        if any(key in r for r in reports.values()):
            lines.append([title, *(_cell(r.get(key)) for r in reports.values())])
    for stage in sorted({s for r in reports.values() for s in r.get("seconds", {})}):
        lines.append(
            [
                f"time: {stage} [s]",
                *(_cell(r.get("seconds", {}).get(stage)) for r in reports.values()),
            ]
        )
    widths = [max(len(row[k]) for row in lines) for k in range(len(lines[0]))]
    text = [
        "  ".join(
            cell.ljust(w) if k == 0 else cell.rjust(w)
            for k, (cell, w) in enumerate(zip(row, widths))
        )
        for row in lines
    ]
    text.insert(1, "-" * len(text[0]))
    source = {r.get("ghost_source") for r in reports.values()} - {None}
    if source:
        text.append(f"ghosts counted by: {', '.join(sorted(source))}")
    return "\n".join(text)


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.2f}"
    return f"{value:,}" if isinstance(value, (int, np.integer)) else str(value)


def report_panels(result: MapResult, trajectory: np.ndarray, max_points: int) -> list[dict]:
    """What report.png draws (``build.picture.plot_raster_panels`` arguments: the raw map with
    removed points in red, and the clean map): small, so another process can draw it."""
    rng = np.random.default_rng(0)
    # A streamed map knows its size before a pass: then one pass samples and counts
    known = isinstance(result, StreamedMap) and result.raw_points is not None
    pick = np.arange(result.raw_points if known else map_sizes(result)[0])
    if len(pick) > max_points:
        pick = np.sort(rng.choice(pick, max_points, replace=False))
    points, moving = sample_points(result, pick, counted_chunks(result))
    counts = map_counts(result)
    after, before = counts["held_out_ghosts_after"], counts["held_out_ghosts_before"]
    seen = (
        "no scan held out"
        if after is None
        else f"held-out rays ({counts['held_out_scans']} scans) see through {after:,} kept "
        f"of {before:,} raw"
    )
    raw, static, removed = counts["raw_points"], counts["static_points"], counts["removed_points"]
    panels = [
        {
            "points": points,
            "moving": moving,
            "trajectory": trajectory[:, :3, 3],
            "title": f"raw map ({raw:,} points)",
            # the legend counts drawn points; name the total so a thinned picture does not mislead
            "moving_name": f"removed points, {removed:,} in all; drawn",
        },
        {
            "points": points[~moving],
            "moving": None,
            "trajectory": trajectory[:, :3, 3],
            "title": f"static map ({static:,} points)\n"
            f"removed by MOS only {counts['removed_by_mos_only']:,}, free space only "
            f"{counts['removed_by_free_space_only']:,}, "
            f"both {counts['removed_by_both']:,}\n"
            f"kept by the guard against MOS {counts['guard_kept_against_mos']:,}\n{seen}",
        },
    ]
    return panels


def sample_points(
    result: MapResult | StreamedMap, pick: np.ndarray, chunks: Iterable[MapResult] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Points and moving flags at the sorted map positions ``pick``, gathered chunk by chunk
    (``chunks``: the map's, as a consumer passes them, e.g. ``counted_chunks``)."""
    points, moving, start = [np.empty((0, 3), np.float32)], [np.empty(0, bool)], 0
    for chunk in map_chunks(result) if chunks is None else chunks:
        stop = start + len(chunk.points)
        inside = pick[(pick >= start) & (pick < stop)] - start
        points.append(chunk.points[inside])
        moving.append(chunk.moving[inside])
        start = stop
    return np.concatenate(points), np.concatenate(moving)
