"""A small build that runs every kernel of a build with the argument types a build passes.

``staticmap compile-kernels`` runs it with numba's JIT, then compiles each version that ran
ahead of time. A 64-beam simulated drive of a few scans, labelled by MambaMOS in this process,
with the free-space pass, the labels, the metrics and both output formats' writers.
"""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path

logger = logging.getLogger(__name__)

FRAMES = 10  # a MambaMOS window (8 scans) and a second one at the default stride


def run_workload(frames: int = FRAMES) -> None:
    logger.info("kernels: two %d-scan simulated builds with numba's JIT", frames)
    quiet = logging.getLogger("staticmap")  # the small build's own messages say nothing here
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        _build_twice(frames)
    finally:
        quiet.setLevel(level)


def _build_twice(frames: int) -> None:
    from staticmap.datasets import open_sequence, write_semantic_kitti
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig
    from staticmap.simulation import SimulationConfig, simulate

    with tempfile.TemporaryDirectory(prefix="staticmap-kernels-") as scratch:
        sequence_dir = Path(scratch) / "sequence"
        write_semantic_kitti(
            sequence_dir,
            simulate(SimulationConfig(frames=frames, seed=1)),
            overwrite=True,
            progress=False,
        )
        for output_format in ("ply", "dynamicmap"):
            config = BuildConfig.model_validate(
                {
                    "pipeline": {"labeler_process": False},
                    "output": {"format": output_format, "labels": True},
                }
            )
            build_static_map(
                open_sequence(sequence_dir), config, Path(scratch) / output_format, progress=False
            )
