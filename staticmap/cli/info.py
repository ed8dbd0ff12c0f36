"""``staticmap info PATH``: what a sequence holds (format, scans, points, labels, poses)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from staticmap.cli.app import app

# What each reader's format name means to someone who did not write the reader.
FORMATS = {
    "semantic-kitti": "KITTI odometry / SemanticKITTI layout (velodyne/*.bin, optional "
    "labels/, poses.txt, calib.txt, times.txt)",
    "kitti-360": "KITTI-360 drive (velodyne_points/data/*.bin)",
    "kitti-raw": "KITTI raw drive (velodyne_points/data/*.bin, oxts/)",
    "dynamicmap": "DynamicMap benchmark (pcd/*.pcd in the world frame)",
    "bin-folder": "a folder of .bin scans (KITTI float32 x, y, z, intensity)",
}


def _yes_no(value: bool) -> str:
    return "yes" if value else "no"


def print_info(info: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    summary = Table(title=f"{info['path']}", show_header=False)
    summary.add_column("field", style="bold")
    summary.add_column("value")
    per_scan = info["points_per_scan"]
    rows = []
    if info.get("read_as") and info["read_as"] != info["path"]:
        rows.append(("read as", info["read_as"]))
    labels = _yes_no(info["has_labels"])
    if info["has_labels"] and info.get("labelled_frames", info["scans"]) < info["scans"]:
        labels += f" ({info['labelled_frames']} of {info['scans']} scans)"
    rows += [
        (
            "format",
            f"{info['format']}: {FORMATS[info['format']]}"
            if info["format"] in FORMATS
            else info["format"],
        ),
        ("scans", str(info["scans"])),
        (
            "points per scan",
            f"min {per_scan['min']}, mean {per_scan['mean']:.1f}, max {per_scan['max']}",
        ),
        ("labels", labels),
        ("poses", _yes_no(info["has_poses"])),
    ]
    if info.get("scans_with_point_times"):
        rows.append(("per-point times", f"{info['scans_with_point_times']} scans (deskewed)"))
    if info.get("sensor"):
        rows.append(("sensor", f"{info['sensor']} (serial {info.get('serial', '?')})"))
    if info.get("topic"):
        rows.append(("topic", f"{info['topic']} ({info['message_type']})"))
    if info.get("fields"):
        rows.append(("fields", ", ".join(f"{f['name']} {f['type']}" for f in info["fields"])))
    if info.get("duration_s") is not None:
        duration = f"{info['duration_s']:.2f} s"
        if info.get("timestamps_assumed"):
            duration = f"unknown: no times.txt, {duration} if the scans are 10 Hz"
        rows.append(("duration", duration))
    if info["trajectory_length_m"] is not None:
        rows.append(("trajectory length", f"{info['trajectory_length_m']:.1f} m"))
    if info["moving_fraction"] is not None:
        rows.append(
            ("moving fraction", f"{100 * info['moving_fraction']:.2f} % of labelled points")
        )
    gt = info.get("ground_truth_map")
    if gt:
        rows.append(("ground-truth map", f"{gt['points']} points, {gt['dynamic_points']} dynamic"))
    for row in rows:
        summary.add_row(*row)
    console.print(summary)
    if info.get("topics"):
        topics = Table(title="topics")
        for column, justify in (("topic", "left"), ("type", "left"), ("messages", "right")):
            topics.add_column(column, justify=justify)
        for name, topic in info["topics"].items():
            topics.add_row(name, topic["type"], str(topic["messages"]))
        console.print(topics)
    if info["labels"]:
        histogram = Table(title="labels")
        for column, justify in (
            ("id", "right"),
            ("name", "left"),
            ("points", "right"),
            ("share", "right"),
        ):
            histogram.add_column(column, justify=justify)
        for row in info["labels"]:
            histogram.add_row(
                str(row["id"]), row["name"], str(row["points"]), f"{100 * row['fraction']:.2f} %"
            )
        console.print(histogram)


@app.command()
def info(
    path: Path = typer.Argument(
        ...,
        help="A sequence folder, a dataset root (with --sequence), a folder of scans, a "
        "ROS bag (.bag, ROS 2 folder, .db3, .mcap) or an Ouster capture (.pcap, .osf).",
    ),
    sequence: Optional[str] = typer.Option(
        None, "--sequence", "-s", help="Sequence id under a KITTI dataset root, e.g. 08."
    ),
    topic: Optional[str] = typer.Option(
        None, "--topic", "-t", help="PointCloud2 topic of a ROS bag (when it has several)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Show what a LiDAR sequence holds: format, scans, points per scan, labels and poses."""
    from staticmap.info import sequence_info

    summary = sequence_info(path, sequence=sequence, progress=True, topic=topic)
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
    else:
        print_info(summary)
