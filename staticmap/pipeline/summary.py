"""The few lines a build prints at its end: what was kept and removed, what the ghost count
measured, where the outputs are and how to look at them.

Two counts must not be mixed: the maps hold points after the voxel map's thinning (at most
``integrator.max_points_per_voxel`` a voxel), while the ground-truth ghost count counts the
moving points of the input scans. The full table (``format_table``) and the stage timings
stay in report.json and are printed with ``staticmap -v``.
"""

from __future__ import annotations

from pathlib import Path

from staticmap.pipeline.files import listed


def build_summary(report: dict, out: str | Path) -> list[str]:
    """The closing lines of ``staticmap build`` and ``staticmap demo`` for ``report``."""
    raw, static, removed = report["raw_points"], report["static_points"], report["removed_points"]
    lines = [
        f"static map: {static:,} of the raw map's {raw:,} points kept, {removed:,} removed "
        f"({_share(removed, raw)})"
    ]
    if removed:
        lines.append(
            f"  removed by MOS and free space {report.get('removed_by_both', 0):,}, "
            f"MOS only {report.get('removed_by_mos_only', 0):,}, free space only "
            f"{report.get('removed_by_free_space_only', 0):,}"
        )
    inputs = report.get("input_points")
    if inputs:
        lines.append(
            f"  the raw map is the {report['frames']:,} scans' {inputs:,} points "
            f"thinned in the voxel map ({_share(raw, inputs)} of them)"
        )
    lines.extend(_ghost_lines(report))
    lines.extend(_pose_lines(report))
    lines.extend(_output_lines(report, Path(out)))
    return lines


def _ghost_lines(report: dict) -> list[str]:
    """What the ghost figures measured: labels, the held-out scans' rays, or nothing."""
    truth = report.get("ground_truth")
    if truth is not None:
        scored = report.get("labelled_frames") or report["frames"]
        return [
            f"ghosts (the input scans' moving points, by the labels of {scored:,} scans): "
            f"{truth['dynamic_points']:,}, {truth['ghosts_after']:,} of them left in the "
            "static map",
            f"  SA {report['SA']:.2f} % of the static points kept, DA {report['DA']:.2f} % "
            f"of the moving ones removed, AA {report['AA']:.2f} %",
        ]
    before, after = report.get("held_out_ghosts_before"), report.get("held_out_ghosts_after")
    if before is None:
        return ["no labels and no held-out scan: no ghost estimate (integrator.holdout_every)"]
    return [
        f"no labels: checked by {report['held_out_scans']:,} held-out scans, whose rays "
        "removed nothing:",
        f"  they see through {before:,} raw map points and {after:,} of the kept ones "
        "(a lower bound on the ghosts left, not a count)",
    ]


def _pose_lines(report: dict) -> list[str]:
    """How the map's poses fit (``registration.quality``), naming the scans that did not."""
    registration = report.get("registration") or {}
    quality = registration.get("smoothed_quality") or registration.get("quality") or {}
    if quality.get("rmse_median") is None:
        return []
    checked = (
        "smoothed" if "smoothed_quality" in registration else registration.get("checked_poses")
    )
    line = (
        f"poses ({checked}): each scan {100 * quality['rmse_median']:.1f} cm rmse off the "
        f"surfaces of the scans before it (median; {100 * quality['rmse_max']:.1f} max)"
    )
    named = []
    for key, what in (("poor_fit_scans", "fit poorly"), ("weak_scans", "weakly constrained")):
        positions = quality.get(key) or []
        if positions:
            more = " ..." if len(positions) > 5 else ""
            named.append(f"{what}: scans {', '.join(map(str, positions[:5]))}{more}")
    unconverged = registration.get("unconverged_scans") or []
    if unconverged:
        named.append(f"ICP did not converge: {len(unconverged)} scans")
    refinement = registration.get("refinement") or {}
    lines = [line]
    if refinement.get("residual_after_cm") is not None:
        lines.append(
            f"  refined against the scans around each: residual {refinement['residual_before_cm']}"
            f" -> {refinement['residual_after_cm']} cm (median)"
        )
        poor = refinement.get("poor_scans") or []
        if poor:
            more = " ..." if len(poor) > 5 else ""
            named.append(f"fit poorly after refining: scans {', '.join(map(str, poor[:5]))}{more}")
    return [*lines, "  " + "; ".join(named) + " (report.json registration)"] if named else lines


def _output_lines(report: dict, out: Path) -> list[str]:
    files = listed("static map", "raw map", "picture", "report")
    lines = [f"wrote {out}/: {files} (all figures and timings), {listed('poses', 'labels')}"]
    if 0 < report.get("labelled_frames", 0) < report["frames"]:
        lines.append(
            f"  ghosts scored on the {report['labelled_frames']} of {report['frames']} "
            "frames that have labels"
        )
    lines.append(f"look at it: staticmap view {out}   (or --save view.png without a display)")
    return lines


def _share(part: int, whole: int) -> str:
    return f"{100.0 * part / whole:.1f} %" if whole else "-"
