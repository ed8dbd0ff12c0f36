"""Without Ray: a plain pool of processes on this machine, one process per drive attempt.

Each attempt runs in a fresh process (spawned, not forked: torch and numba threads do not fork
well) that sends its row back through a pipe; one that dies without a row is tried again, up to
``retries`` times, as Ray's ``max_retries`` does."""

from __future__ import annotations

import logging
import multiprocessing
from collections import deque
from multiprocessing.connection import wait
from typing import Callable, Iterable

from staticmap.pipeline.many.drives import DriveJob
from staticmap.pipeline.many.task import run_drive

logger = logging.getLogger(__name__)


def run_in_processes(
    jobs: Iterable[DriveJob], at_once: int, retries: int, done: Callable[[dict], None]
) -> None:
    """Run every job, at most ``at_once`` at a time; ``done(row)`` as each drive ends."""
    context = multiprocessing.get_context("spawn")
    pending = deque((job, 1) for job in jobs)
    running: dict = {}  # sentinel -> (process, reader, job, attempt)
    while pending or running:
        while pending and len(running) < max(1, at_once):
            job, attempt = pending.popleft()
            reader, writer = context.Pipe(duplex=False)
            # Not a daemon: the build starts its own labeler process.
            process = context.Process(target=_attempt, args=(job, writer), name=f"drive {job.name}")
            process.start()
            writer.close()
            running[process.sentinel] = (process, reader, job, attempt)
        for sentinel in wait(list(running)):
            process, reader, job, attempt = running.pop(sentinel)
            row = _received(reader)
            process.join()
            if row is not None:
                done({**row, "attempts": attempt})
            elif attempt <= retries:
                logger.warning(
                    "drive %s: its process died (exit code %s); trying again (attempt %d)",
                    job.name,
                    process.exitcode,
                    attempt + 1,
                )
                pending.append((job, attempt + 1))
            else:
                done(
                    {
                        "drive": job.name,
                        "input": job.path,
                        "out": job.out,
                        "status": "failed",
                        "error": f"its process died (exit code {process.exitcode}) in each of "
                        f"{attempt} attempts",
                        "attempts": attempt,
                    }
                )


def _received(reader) -> dict | None:
    try:
        return reader.recv() if reader.poll() else None
    except (EOFError, OSError):
        return None
    finally:
        reader.close()


def _attempt(job: DriveJob, writer) -> None:
    writer.send(run_drive(job))
    writer.close()
