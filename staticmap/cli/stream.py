"""``staticmap stream SEQ --out DIR``: a sequence played as if live through the online mapper."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path
from typing import Optional

import typer

from staticmap.cli.app import app


class StreamPoses(str, Enum):
    odometry = "odometry"
    ground_truth = "ground-truth"


@app.command()
def stream(
    sequence: Path = typer.Argument(..., help="Any sequence `build` reads: a bag, a folder, ..."),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder (snapshots, then the map)."),
    rate: Optional[float] = typer.Option(
        None,
        help="Scans per second to play at; 0 = as fast as the mapper takes them "
        "[default: the recorded rate, from the scans' timestamps].",
    ),
    snapshot_every: int = typer.Option(
        50, "--snapshot-every", min=1, help="Write OUT/static_map.ply every N scans."
    ),
    topic: Optional[str] = typer.Option(
        None, "--topic", "-t", help="PointCloud2 topic of a ROS bag (when it has several)."
    ),
    sequence_id: Optional[str] = typer.Option(
        None, "--sequence", "-s", help="Sequence id under a dataset root."
    ),
    labeler: Optional[str] = typer.Option(None, help="mambamos (default), oracle or none."),
    weights: Optional[Path] = typer.Option(None, help="MambaMOS weights (default: shipped)."),
    mos_stride: Optional[int] = typer.Option(
        None, "--mos-stride", min=1, help="Run MambaMOS on every K-th scan's window [8]."
    ),
    poses: StreamPoses = typer.Option(
        StreamPoses.odometry, help="odometry (KISS-ICP, scan by scan) or the sequence's own."
    ),
    config: Optional[Path] = typer.Option(
        None, "--config", "-c", help="YAML with OnlineConfig sections."
    ),
    overwrite: bool = typer.Option(
        False, help="Replace an earlier run in OUT (only a folder this tool wrote)."
    ),
) -> None:
    """Play SEQ as if the sensor were driving: each scan's pose and moving points at once,
    a static map that grows, snapshots of it every N scans, the outputs of `build` at the end
    (and at Ctrl-C, after the scan in hand).

    Example: [bold]staticmap stream drive.bag --out live --rate 0 --snapshot-every 20[/bold]
    """
    from staticmap import open_sequence
    from staticmap.config import load_config
    from staticmap.output_folder import check_output
    from staticmap.pipeline.online_config import OnlineConfig
    from staticmap.pipeline.stream import stream_sequence

    check_output(out, overwrite, inputs=[sequence, config, weights])
    settings = load_config(OnlineConfig, config, labeler={"name": labeler, "stride": mos_stride})
    data = open_sequence(sequence, sequence=sequence_id, topic=topic)
    live = _LiveLine(sys.stderr)
    report = stream_sequence(
        data,
        out,
        settings,
        weights=weights or "default",
        rate=rate,
        snapshot_every=snapshot_every,
        overwrite=overwrite,
        on_status=live,
        given_poses=poses is StreamPoses.ground_truth,
    )
    live.end()
    played = report["stream"]
    latency = report["online"]["latency"]
    stopped = " (interrupted: the map so far)" if played["interrupted"] else ""
    typer.echo(
        f"{played['scans_played']} of {played['of_scans']} scans{stopped}: "
        f"latency p50 {latency['p50_s']:.3f} s, p95 {latency['p95_s']:.3f} s, "
        f"max {latency['max_s']:.3f} s; {played['snapshots']} snapshots"
    )
    typer.echo(
        f"static map: {report['static_points']:,} of the raw map's {report['raw_points']:,} points"
    )
    typer.echo(f"wrote {out}: static_map.ply, raw_map.ply, poses.txt, labels/, report.json")


class _LiveLine:
    """One status line, rewritten in place on a terminal, one line per snapshot elsewhere."""

    def __init__(self, stream):
        self.stream, self.tty, self.shown = stream, stream.isatty(), False

    def __call__(self, status: dict) -> None:
        share = status["moving_share"]
        line = (
            f"{status['scans']} scans  {status['scans_per_s']:.2f} scans/s  "
            f"latency {status['latency_s']:.2f} s (p95 {status['p95_s']:.2f})  "
            f"map {status['map_points']:,} points  "
            f"moving {'-' if share is None else f'{100 * share:.1f} %'}"
        )
        if status["behind_s"] > 0.05:
            line += f"  {status['behind_s']:.1f} s behind"
        if self.tty:
            self.stream.write("\r\033[K" + line)
            self.stream.flush()
            self.shown = True
        elif status["snapshot"]:
            self.stream.write(line + "  (snapshot)\n")

    def end(self) -> None:
        if self.shown:
            self.stream.write("\n")
