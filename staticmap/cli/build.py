"""``staticmap build`` (sequence -> clean static map + ghost report) and ``staticmap compare``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from staticmap.cli.app import app
from staticmap.pipeline.files import FILES

BUILD_HELP = (
    "Build a clean static map of a LiDAR sequence: poses (KISS-ICP, the pose graph), moving "
    "points (MambaMOS), the voxel map without them, and the ghost figures.\n\n"
    "Writes static_map.ply, raw_map.ply, report.png, report.json, poses.txt and labels/ into "
    "--out (default: SEQUENCE_staticmap beside the sequence); look at the result with "
    "[bold]staticmap view OUT[/bold]. Try it on the demo's scans: "
    "[bold]staticmap build staticmap_demo/sequence[/bold]."
)


@app.command(help=BUILD_HELP)
def build(
    sequence: Path = typer.Argument(
        ...,
        help="Sequence folder (SemanticKITTI, KITTI raw, scan "
        "folder, DynamicMap), ROS bag, MCAP or Ouster capture.",
    ),
    out: Optional[Path] = typer.Option(
        None,
        "--out",
        "-o",
        help="Output folder, created (default: SEQUENCE_staticmap beside the sequence).",
    ),
    overwrite: bool = typer.Option(
        False,
        "--overwrite",
        help="Replace an earlier run in --out (only a folder this tool wrote).",
    ),
    labeler: Optional[str] = typer.Option(
        None, help="mambamos (default), oracle (ground truth) or none."
    ),
    weights: Optional[Path] = typer.Option(None, help="MambaMOS weights (default: shipped)."),
    mos_stride: Optional[int] = typer.Option(
        None, "--mos-stride", min=1, help="Predict every k-th MambaMOS window (1: every one)."
    ),
    device: Optional[str] = typer.Option(
        None, help="MambaMOS's torch device: cpu (default), cuda, cuda:N or auto."
    ),
    config: Optional[Path] = typer.Option(
        None, "--config", "-c", help="YAML with BuildConfig sections."
    ),
    frames: Optional[str] = typer.Option(None, help="Frame range A:B (B excluded)."),
    poses: Optional[str] = typer.Option(None, help="smoothed (default), odometry or ground-truth."),
    format: Optional[str] = typer.Option(None, "--format", help="ply (default) or dynamicmap."),
    dataset_sequence: Optional[str] = typer.Option(
        None, "--sequence", "-s", help="Sequence id under a dataset root."
    ),
    topic: Optional[str] = typer.Option(
        None, "--topic", "-t", help="Point-cloud topic of a ROS bag with several."
    ),
    ego: Optional[str] = typer.Option(
        None,
        "--ego",
        help="The ego vehicle's own returns: auto "
        "(default: the roof box and the returns that stay in "
        "place in the sensor frame), box or off (crop.ego).",
    ),
    adapt: bool = typer.Option(
        False,
        "--adapt",
        help="Fine-tune MambaMOS on this drive first (minutes; see mambamos adapt).",
    ),
) -> None:
    from staticmap.config import load_config
    from staticmap.datasets import open_sequence
    from staticmap.errors import DataError
    from staticmap.labelers.preflight import check_labeler
    from staticmap.output_folder import check_output
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig

    # Before any work (the build takes the lock when it starts): output, config, weights, device.
    out = out if out is not None else default_out(sequence)
    check_output(out, overwrite, inputs=[sequence, config, weights])
    overrides = {
        "labeler": labeler_overrides(labeler, weights, mos_stride, device),
        "poses": {"source": poses},
        "output": {"format": format},
        "crop": {"ego": ego},
        "adapt": {"enabled": True if adapt else None},
    }
    settings = load_config(BuildConfig, config, **overrides)
    if weights is not None and settings.labeler.name != "mambamos":
        raise DataError(
            weights, f"--weights is for the mambamos labeler, not {settings.labeler.name!r}"
        )
    check_labeler(settings.labeler)
    data = open_sequence(sequence, dataset_sequence, topic=topic)
    # The run is written beside OUT and moved into place when complete.
    report = build_static_map(data, settings, out, frames=frames, overwrite=overwrite)
    echo_summary(report, out)
    if "adapted_weights" in report:
        kept = "adapted" if report["adaptation"]["adopted"] else "the starting weights, kept"
        typer.echo(f"wrote {out}/{report['adapted_weights']} ({kept}) and {report['adapted_card']}")


def labeler_overrides(
    labeler: str | None, weights: Path | None, mos_stride: int | None, device: str | None
) -> dict:
    """The ``labeler`` section the command-line options give (None: the config's value)."""
    return {
        "name": labeler,
        "weights": str(weights) if weights else None,
        "stride": mos_stride,
        "device": device,
    }


def default_out(sequence: Path) -> Path:
    """``SEQUENCE_staticmap`` beside the sequence (a folder, or a bag or capture file)."""
    sequence = Path(sequence).expanduser()
    whole = sequence.resolve() if sequence.name in ("", ".", "..") else sequence
    name = whole.stem if whole.is_file() else whole.name
    return whole.with_name(f"{name}_staticmap")


def echo_summary(report: dict, out: Path) -> None:
    """A build's closing lines; with ``-v`` first the whole table with the stage timings."""
    from staticmap.logs import verbose
    from staticmap.pipeline.report import format_table
    from staticmap.pipeline.summary import build_summary

    if verbose():
        typer.echo(format_table({f"{report['labeler']} labeler": report}))
    for line in build_summary(report, out):
        typer.echo(line)


@app.command()
def compare(
    raw: Path = typer.Argument(..., help="The raw (uncleaned) map, PLY or PCD."),
    clean: Path = typer.Argument(..., help="The clean map, PLY or PCD."),
    gt: Optional[Path] = typer.Option(
        None, "--gt", help="Sequence for ghost counts (labels or rays)."
    ),
    poses_file: Optional[Path] = typer.Option(
        None,
        "--poses",
        help="KITTI poses of the maps' frame (default: poses.txt beside CLEAN, "
        "else the sequence's own poses).",
    ),
    frames: Optional[str] = typer.Option(
        None, help="Frames of SEQ the maps hold (default: from report.json beside CLEAN)."
    ),
) -> None:
    """Print the ghost table of two maps (by ground-truth labels, or by free-space conflicts).

    Example: [bold]staticmap compare map/raw_map.ply map/static_map.ply --gt data/sim[/bold]
    """
    from staticmap.compare import compare_maps
    from staticmap.datasets import open_sequence
    from staticmap.errors import DataError
    from staticmap.integrator import IntegratorConfig
    from staticmap.integrator.result import EVIDENCE_ROWS
    from staticmap.io.kitti import read_kitti_poses
    from staticmap.pipeline.inputs import FrameRange, parse_frames
    from staticmap.pipeline.report import format_table
    from staticmap.progress import working

    _check_same_run(raw, clean)
    maps = {"raw": _read_points(raw), "clean": _read_points(clean)}
    report_file = clean.parent / FILES["report"]
    built = _read_report(report_file) if report_file.exists() else {}
    sequence = poses = None
    if gt is not None:
        data = open_sequence(gt)
        if frames is None and "frame_range" in built:
            start, stop = built["frame_range"]
            frames = f"{start}:{stop}"
        sequence = FrameRange(data, parse_frames(frames, len(data)))
        if poses_file is None and (clean.parent / FILES["poses"]).exists():
            poses_file = clean.parent / FILES["poses"]
        poses = read_kitti_poses(poses_file) if poses_file else sequence.poses
        if poses is None or len(poses) != len(sequence):
            raise DataError(poses_file or gt, f"need {len(sequence)} poses for the frames compared")
        if poses_file is None:  # the sequence's poses are in the input frame, not the map's
            poses = _in_map_frame(poses, clean)
    # The build's own free-space settings, and its held-out scans (not circular).
    integrator = IntegratorConfig(pose_error=built.get("free_space_pose_error", 1))
    with working("scoring the maps by the labels", sequence is not None and sequence.has_labels):
        reports = compare_maps(
            maps,
            sequence,
            poses,
            integrator,
            progress=True,
            held_out_every=built.get("held_out_every", 0),
        )
    raw = reports["raw"]
    held = raw.get("static_points", 0) + raw.get("dynamic_points", 0)  # labelled, in the raw map
    for key in EVIDENCE_ROWS:  # what removed the clean map's points, from its build report
        if key in built:
            reports["clean"][key] = built[key]
    for report in reports.values():
        report["raw_points"] = len(maps["raw"])
        report["static_points"] = report["points"]
        report["removed_points"] = len(maps["raw"]) - report["points"]
        if "ghosts" in report:
            report["ghosts_after"] = report["ghosts"]
    typer.echo(format_table(reports))
    if "DA" in reports["raw"]:
        typer.echo(
            f"scored on the {held:,} labelled points the raw map holds (a point its voxel "
            "thinning left out counts for neither map): the raw map's DA and AA are 0, the "
            "scale's zero for the clean column to beat"
        )
    if gt is None:
        typer.echo(
            "ghost points: pass --gt SEQ (labels give SA/DA; without labels its rays "
            "give free-space conflicts)"
        )


def _check_same_run(raw: Path, clean: Path) -> None:
    """Refuse maps of two different builds (e.g. one left by a killed overwrite in old versions):
    their point counts would be compared as if one were cleaned from the other."""
    from staticmap.errors import DataError

    ids = {path: _run_id(path) for path in (raw, clean)}
    report_file = clean.parent / FILES["report"]
    if report_file.exists() and ids[clean] is not None:
        try:
            ids[report_file] = _read_report(report_file).get("run_id")
        except (OSError, ValueError):
            ids[report_file] = None
    known = {path: run for path, run in ids.items() if run is not None}
    if len(set(known.values())) > 1:
        runs = ", ".join(f"{path.name}: {run[:8]}" for path, run in known.items())
        raise DataError(
            clean,
            f"these files come from different builds ({runs}); compare "
            "the raw and static maps of one build",
        )


def _in_map_frame(poses, clean: Path):
    """Input-frame poses shifted by the origin in the map's PLY header (see local_frame)."""
    from staticmap.io.ply import read_ply_comments
    from staticmap.local_frame import read_origin, shifted

    if clean.suffix.lower() != ".ply":
        return poses
    return shifted(poses, read_origin(read_ply_comments(clean)))


def _run_id(path: Path) -> str | None:
    """The ``run_id`` comment of a PLY map (None for other files or maps without one)."""
    if path.suffix.lower() != ".ply" or not path.is_file():
        return None
    from staticmap.io.ply import read_ply_comments

    for comment in read_ply_comments(path):
        key, _, value = comment.partition(" ")
        if key == "run_id" and value:
            return value.strip()
    return None


def _read_points(path: Path):
    import numpy as np

    from staticmap.errors import DataError

    if path.suffix.lower() == ".pcd":
        from staticmap.io.pcd import read_pcd

        columns, _viewpoint = read_pcd(path)
    elif path.suffix.lower() == ".ply":
        from staticmap.io.ply import read_ply

        columns = read_ply(path)
    else:
        raise DataError(path, "a map must be a .ply or .pcd file")
    if not {"x", "y", "z"} <= set(columns):
        raise DataError(path, "the map has no x, y, z columns")
    return np.stack([columns["x"], columns["y"], columns["z"]], axis=1).astype(np.float32)


def _read_report(path: Path) -> dict:
    """A report.json beside a map, read within bounds; a damaged one is a one-line error."""
    from mambamos.files.reading import read_text
    from staticmap.errors import DataError

    try:
        report = json.loads(read_text(path, "report"))
    except ValueError as error:
        if isinstance(error, DataError):
            raise
        raise DataError(path, f"not a report.json ({error})") from None
    if not isinstance(report, dict):
        raise DataError(path, "not a report.json (not a JSON object)")
    return report
