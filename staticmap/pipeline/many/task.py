"""One drive's build, as ``staticmap build SEQ --out OUT`` runs it, in whatever process or node
runs the task; returns the drive's row of the summary (its error instead of raising)."""

from __future__ import annotations

import logging
import os
import socket
import time
import traceback
from pathlib import Path

from staticmap.pipeline.files import FILES
from staticmap.pipeline.many.drives import DriveJob

logger = logging.getLogger(__name__)


def run_drive(job: DriveJob) -> dict:
    """Build ``job``'s drive into ``job.out`` (atomically, as ``build``); the summary row.

    A bad drive (a corrupt scan, a wrong format) is an error in the row, so the batch goes on;
    a process that dies (killed, out of memory) leaves its work folder, which the next attempt
    (Ray's ``max_retries``) removes before it builds."""
    os.environ.update(job.env)
    started = time.perf_counter()
    row = {"drive": job.name, "input": job.path, "out": job.out, **where_it_runs()}
    try:
        report = _build(job)
    except Exception as error:  # noqa: BLE001 (any failure of one drive is that drive's row)
        logger.debug("drive %s failed:\n%s", job.name, traceback.format_exc())
        return {
            **row,
            "status": "failed",
            "error": f"{type(error).__name__}: {error}",
            "seconds": round(time.perf_counter() - started, 2),
        }
    return {
        **row,
        **report_row(report),
        "status": "built",
        "seconds": round(time.perf_counter() - started, 2),
    }


def _build(job: DriveJob) -> dict:
    from staticmap.datasets import open_sequence
    from staticmap.labelers.preflight import check_labeler
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig

    settings = BuildConfig.model_validate(job.settings)
    check_labeler(settings.labeler)
    data = open_sequence(Path(job.path), job.sequence, topic=job.topic)
    return build_static_map(
        data, settings, job.out, frames=job.frames, progress=False, overwrite=job.overwrite
    )


def report_row(report: dict) -> dict:
    """The summary's figures of one build's report: scans, kept share, ghosts."""
    raw, static = report.get("raw_points"), report.get("static_points")
    return {
        "scans": report.get("frames"),
        "raw_points": raw,
        "static_points": static,
        "kept_percent": round(100.0 * static / raw, 2) if raw else None,
        "ghosts_before": report.get("ghosts_before"),
        "ghosts_after": report.get("ghosts_after"),
        "ghost_source": report.get("ghost_source"),
    }


def read_row(job: DriveJob) -> dict:
    """The row of a drive whose complete output is already there (skipped)."""
    import json

    report = json.loads((Path(job.out) / FILES["report"]).read_text(encoding="utf-8"))
    return {
        "drive": job.name,
        "input": job.path,
        "out": job.out,
        **report_row(report),
        "status": "skipped",
        "seconds": 0.0,
    }


def where_it_runs() -> dict:
    """The host, process and (on Ray) node that ran the task."""
    facts = {"host": socket.gethostname(), "pid": os.getpid()}
    try:
        import ray
    except ImportError:
        return facts
    if ray.is_initialized():
        context = ray.get_runtime_context()
        facts.update(node_id=context.get_node_id(), node_ip=ray.util.get_node_ip_address())
    return facts
