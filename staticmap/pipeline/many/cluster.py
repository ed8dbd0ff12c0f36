"""On Ray: one task per drive, as many at once as the cluster has CPUs for (``cpus`` each).

``connect(address)`` joins a cluster (``"auto"``: the one ``ray start`` began on this machine,
or ``$RAY_ADDRESS``; an ``IP:PORT``) or, with None, starts a Ray instance on this machine; a
worker that dies is retried by Ray (``max_retries``); the files are written by the node that
runs the task, so ``out`` must be on a file system every node sees at the same path."""

from __future__ import annotations

import logging
from contextlib import contextmanager
from typing import Callable, Iterable, Iterator

from staticmap.pipeline.many.drives import DriveJob
from staticmap.pipeline.many.task import run_drive

logger = logging.getLogger(__name__)


@contextmanager
def connect(address: str | None) -> Iterator[dict]:
    """Ray, initialised (an instance already running in this process is used as it is); yields
    the cluster's facts (address, nodes, CPUs); shuts down what it started."""
    import ray

    started = not ray.is_initialized()
    if started:
        ray.init(
            address=address or "local",
            include_dashboard=False,
            log_to_driver=False,
            configure_logging=False,
        )
    try:
        nodes = [node for node in ray.nodes() if node.get("Alive")]
        yield {
            "address": address or "local",
            "nodes": len(nodes),
            "cpus": int(ray.cluster_resources().get("CPU", 0)),
            "node_cpus": max((int(node["Resources"].get("CPU", 0)) for node in nodes), default=0),
        }
    finally:
        if started:
            ray.shutdown()


def run_on_ray(
    jobs: Iterable[DriveJob], cpus: float, retries: int, done: Callable[[dict], None]
) -> None:
    """One Ray task per job (``cpus`` CPUs each, ``retries`` retries of a dead worker);
    ``done(row)`` as each ends, in the order they end."""
    import ray

    remote = ray.remote(run_drive).options(num_cpus=cpus, max_retries=retries)
    refs = {remote.remote(job): job for job in jobs}
    while refs:
        ready, _ = ray.wait(list(refs), num_returns=1)
        for ref in ready:
            job = refs.pop(ref)
            try:
                row = ray.get(ref)
            except ray.exceptions.RayError as error:  # the worker died on every attempt
                first = str(error).strip().splitlines()[0] if str(error).strip() else ""
                row = {
                    "drive": job.name,
                    "input": job.path,
                    "out": job.out,
                    "status": "failed",
                    "error": f"{type(error).__name__} after {retries + 1} attempts: {first}",
                }
            done(row)
