"""``build_many``: plan the drives, run their builds (Ray or a process pool), sum them up."""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path
from typing import Sequence

from tqdm import tqdm

from staticmap.errors import StaticMapError
from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.many.drives import (
    DriveJob,
    is_complete,
    name_drives,
    passed_env,
    preflight,
)
from staticmap.pipeline.many.summary import make_summary, write_summary
from staticmap.pipeline.many.task import read_row

logger = logging.getLogger(__name__)


def build_many(
    drives: Sequence[str | Path],
    out: str | Path,
    config: BuildConfig | None = None,
    *,
    ray: str | None = None,
    processes: bool = False,
    cpus_per_drive: float = 2,
    retries: int = 2,
    overwrite: bool = False,
    frames: str | None = None,
    inputs: Sequence[str | Path | None] = (),
    topic: str | None = None,
    progress: bool = True,
) -> dict:
    """Build every drive into ``out/<drive name>/`` as ``staticmap build`` would; the summary.

    ``ray``: a cluster's address (``"auto"``, ``IP:PORT``); None starts a Ray instance on this
    machine (a process pool when Ray is not installed, or with ``processes``). A drive whose
    complete output is there is skipped unless ``overwrite``; a failed drive is a row with its
    error. ``inputs``: more files the builds read (a config file), never written over;
    ``topic``: the point-cloud topic of bags with several."""
    out = Path(os.path.abspath(out))
    drives = [Path(os.path.abspath(drive)) for drive in drives]
    settings = drive_settings(config, cpus_per_drive)
    weights = config.labeler.weights if config and config.labeler.name == "mambamos" else None
    rows: dict[str, dict] = {}
    jobs = []
    for name, drive in zip(name_drives(drives), drives):
        job = DriveJob(
            name,
            str(drive),
            str(out / name),
            settings,
            frames,
            overwrite,
            topic=topic,
            env=passed_env(),
        )
        if not overwrite and is_complete(Path(job.out)):
            rows[name] = read_row(job)
        elif problem := preflight(Path(job.out), overwrite, [drive, weights, *inputs]):
            rows[name] = {
                "drive": name,
                "input": job.path,
                "out": job.out,
                "status": "failed",
                "error": problem,
            }
        else:
            jobs.append(job)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    facts = _run(jobs, ray, processes, cpus_per_drive, retries, rows, progress)
    ordered = [rows[name] for name in name_drives(drives)]
    summary = make_summary(ordered, facts, time.perf_counter() - started)
    summary["summary_file"] = str(write_summary(out, summary))
    return summary


def drive_settings(config: BuildConfig | None, cpus_per_drive: float) -> dict:
    """The settings each drive's build gets: only the fields that were set (the build derives
    the others from the drive, as ``build`` does), and KISS-ICP's threads sized to the drive's
    CPUs unless given (its default, all cores, has drives built side by side each take the
    whole machine)."""
    settings = (config or BuildConfig()).model_dump(mode="json", exclude_unset=True)
    chain = settings.setdefault("poses", {}).setdefault("chain", {})
    chain.setdefault("odometry", {}).setdefault("max_num_threads", max(1, int(cpus_per_drive)))
    return settings


def _run(jobs, address, processes, cpus, retries, rows, progress) -> dict:
    """Run the jobs on the backend that is there; the facts of how they ran."""
    if not jobs:  # every drive skipped or refused: no Ray instance to start
        return {"backend": "nothing to build", "cpus_per_drive": cpus, "retries": retries}
    bar = tqdm(total=len(jobs), desc="drives", unit="drive", disable=not progress or not jobs)
    started, scans = time.perf_counter(), 0

    def done(row: dict) -> None:
        nonlocal scans
        rows[row["drive"]] = row
        if row.get("status") == "built":
            scans += row.get("scans") or 0
        if row.get("status") == "failed":
            logger.warning("drive %s failed: %s", row["drive"], row.get("error"))
        bar.update(1)
        bar.set_postfix_str(f"{scans / max(time.perf_counter() - started, 1e-9):.2f} scans/s")

    with bar:
        if not processes and _ray_installed(address):
            from staticmap.pipeline.many.cluster import connect, run_on_ray

            with connect(address) as cluster:
                if cluster["node_cpus"] and cpus > cluster["node_cpus"]:
                    logger.warning(
                        "%s CPUs a drive, but no node has more than %d: %d it is",
                        cpus,
                        cluster["node_cpus"],
                        cluster["node_cpus"],
                    )
                    cpus = cluster["node_cpus"]
                run_on_ray(jobs, cpus, retries, done)
            return {"backend": "ray", "cpus_per_drive": cpus, "retries": retries, **cluster}
        from staticmap.pipeline.many.processes import run_in_processes

        at_once = max(1, int((os.cpu_count() or 1) // max(cpus, 1)))
        run_in_processes(jobs, at_once, retries, done)
    return {
        "backend": "processes",
        "cpus_per_drive": cpus,
        "retries": retries,
        "at_once": at_once,
        "cpus": os.cpu_count(),
    }


def _ray_installed(address: str | None) -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        if address is not None:
            raise StaticMapError(
                f"--ray {address} needs Ray: pip install 'staticmap[ray]'"
            ) from None
        logger.warning("Ray is not installed: the drives run in a process pool on this machine")
        return False
    return True
