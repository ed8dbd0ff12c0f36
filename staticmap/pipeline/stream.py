"""``staticmap stream``: play a sequence through an ``OnlineMapper`` as if it came live.

Scans are handed over at the recorded rate (their timestamps), at ``rate`` scans a second, or as
fast as the mapper takes them (``rate`` 0); a mapper slower than the sensor gets every scan
anyway, late (the live line says by how much). Every ``snapshot_every`` scans the static map
goes to ``OUT/static_map.ply``: written in a hidden work folder inside OUT and renamed over the
previous snapshot, so a kill at any moment leaves the last complete one (and at most a hidden
partial file that the next run into OUT removes). At the end, or at Ctrl-C, the mapper is closed
and the outputs of ``build`` replace the folder (atomically, ``OnlineMapper.save``).
"""

from __future__ import annotations

import logging
import os
import shutil
import signal
import threading
import time
import uuid
from pathlib import Path
from typing import Callable

import numpy as np

from staticmap.io.ply import PlyWriter
from staticmap.output_folder import check_output
from staticmap.output_policy import write_marker
from staticmap.pipeline.files import FILES
from staticmap.pipeline.online import OnlineMapper
from staticmap.pipeline.online_config import OnlineConfig

logger = logging.getLogger(__name__)

SNAPSHOT_WORK = ".staticmap-work-snapshot"  # bookkeeping: the next run into OUT removes it


def stream_sequence(
    sequence,
    out: str | Path,
    config: OnlineConfig | None = None,
    weights: str | Path | None = "default",
    rate: float | None = None,
    snapshot_every: int = 50,
    overwrite: bool = False,
    on_status: Callable[[dict], None] | None = None,
    given_poses: bool = False,
) -> dict:
    """Stream ``sequence`` into ``out``; returns the final report (``stream`` in it: scans
    played, whether interrupted, snapshots written, the rate asked)."""
    out = check_output(out, overwrite, inputs=[sequence.path])
    if snapshot_every < 1:
        raise ValueError(f"snapshot_every must be at least 1, not {snapshot_every}")
    out.mkdir(parents=True, exist_ok=True)
    write_marker(out, "stream", uuid.uuid4().hex)  # an unfinished stream's folder is ours
    shutil.rmtree(out / SNAPSHOT_WORK, ignore_errors=True)
    mapper = OnlineMapper(config, weights=weights)
    played, snapshots = 0, 0
    clock = _Clock(rate)
    start = time.perf_counter()
    with _StopOnInterrupt() as stop:
        for position in range(len(sequence)):
            if stop.asked:
                break
            scan = sequence[position]
            clock.wait(scan.timestamp)
            result = mapper.add(
                scan.points,
                timestamp=scan.timestamp,
                intensity=scan.intensity,
                pose=scan.pose if given_poses else None,
                labels=scan.labels,
            )
            played += 1
            snapshot = played % snapshot_every == 0
            if snapshot:
                write_snapshot(mapper, out)
                snapshots += 1
            if on_status is not None:
                on_status(_status(mapper, result, played, start, clock, snapshot))
    interrupted = stop.asked
    if interrupted:
        logger.warning("interrupted after %d scans: saving the map so far", played)
    try:
        mapper.close()
        extra = {
            "stream": {
                "scans_played": played,
                "of_scans": len(sequence),
                "interrupted": interrupted,
                "snapshots": snapshots,
                "rate": rate,
                "seconds": round(time.perf_counter() - start, 2),
                "sequence": str(sequence.path),
            }
        }
        return mapper.save(out, overwrite=True, extra=extra)
    finally:
        mapper.cleanup()


def write_snapshot(mapper: OnlineMapper, out: Path) -> Path:
    """The static map now as ``out/static_map.ply``, renamed over the previous one whole."""
    work = out / SNAPSHOT_WORK
    work.mkdir(exist_ok=True)
    points = mapper.static_map()
    path = work / FILES["static map"]
    dtypes = dict.fromkeys(("x", "y", "z"), np.float32)
    with PlyWriter(path, dtypes, len(points), ["snapshot", f"scans {len(mapper)}"]) as ply:
        ply.write({"x": points[:, 0], "y": points[:, 1], "z": points[:, 2]})
    target = out / FILES["static map"]
    os.replace(path, target)
    return target


class _StopOnInterrupt:
    """Ctrl-C (SIGINT) asks the loop to stop after the scan in hand, so the mapper is whole
    when the final map is saved; a second Ctrl-C interrupts at once."""

    def __init__(self):
        self.asked = False
        self._previous = None

    def _handle(self, number, frame) -> None:
        if self.asked:
            raise KeyboardInterrupt
        self.asked = True

    def __enter__(self) -> _StopOnInterrupt:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


class _Clock:
    """When to hand over a scan: at its timestamp's offset from the first (recorded rate), at
    ``rate`` scans a second, or at once (``rate`` 0)."""

    def __init__(self, rate: float | None):
        self.rate, self.first, self.started, self.count = rate, None, None, 0
        self.behind = 0.0  # seconds the last scan came after its time

    def wait(self, timestamp: float) -> None:
        now = time.perf_counter()
        if self.started is None:
            self.first, self.started = float(timestamp), now
        if self.rate == 0:
            due = now
        elif self.rate is None:
            due = self.started + float(timestamp) - self.first
        else:
            due = self.started + self.count / self.rate
        self.count += 1
        if due > now:
            time.sleep(due - now)
        self.behind = max(0.0, now - due)


def _status(mapper: OnlineMapper, result, played: int, start: float, clock, snapshot) -> dict:
    """What the live line shows."""
    labelled = [flags for flags in result.labels.values()]
    points = sum(len(f) for f in labelled)
    return {
        "scans": played,
        "scans_per_s": played / max(time.perf_counter() - start, 1e-9),
        "latency_s": result.seconds,
        "p95_s": float(np.percentile(mapper.seconds, 95)),
        "map_points": mapper.integrator.stored_points,
        "moving_share": (sum(int(f.sum()) for f in labelled) / points) if points else None,
        "behind_s": clock.behind,
        "snapshot": snapshot,
    }
