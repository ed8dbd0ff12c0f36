"""Seconds per stage of a build, and when each stage ran (the timeline of both processes).

The timeline shows whether the two cores are busy: each stage's first start and last end in
seconds since the build started, the labeler process's stages beside the build's (they are
sent as wall-clock times, so both processes share one clock).
"""

from __future__ import annotations

import logging
import os
import time
from contextlib import contextmanager
from pathlib import Path

logger = logging.getLogger(__name__)

PAUSE_ENV = "STATICMAP_PAUSE_AT"  # "STAGE:MARKER": crash tests kill the build at a stage
# "STAGE:MARKER": the first build to reach STAGE creates MARKER and dies at once (os._exit), as
# a killed worker would; later builds (MARKER exists) go on. The retry tests of build-many.
CRASH_ENV = "STATICMAP_CRASH_AT"


class StageTimer(dict):
    """Seconds per stage (wall; ``cpu``: this process's CPU seconds; ``spans``: first start
    and last end since the timer was made); pauses at the stage named in $STATICMAP_PAUSE_AT
    (crash tests)."""

    def __init__(self):
        super().__init__()
        self.cpu: dict[str, float] = {}
        self.spans: dict[str, list[float]] = {}
        self.started = time.time()  # wall clock: comparable with the labeler process's

    @contextmanager
    def __call__(self, stage: str):
        _pause_if_asked(stage)
        start, cpu, clock = time.perf_counter(), time.process_time(), time.time()
        try:
            yield
        finally:
            self[stage] = self.get(stage, 0.0) + time.perf_counter() - start
            self.cpu[stage] = self.cpu.get(stage, 0.0) + time.process_time() - cpu
            self.span(stage, clock, time.time())

    def span(self, stage: str, start: float, end: float) -> None:
        """Widen ``stage``'s span to the wall-clock times ``start``..``end``."""
        first, last = start - self.started, end - self.started
        if stage in self.spans:
            first, last = min(first, self.spans[stage][0]), max(last, self.spans[stage][1])
        self.spans[stage] = [first, last]

    def timeline(self) -> dict[str, list[float]]:
        """Stage -> [first start, last end] in seconds since the build began, by start."""
        ordered = sorted(self.spans.items(), key=lambda item: item[1][0])
        return {stage: [round(first, 2), round(last, 2)] for stage, (first, last) in ordered}

    def merge_worker(self, seconds: dict[str, float] | None, waited: float) -> None:
        """The worker's stages into the build's, once, at the end (``seconds``: the worker's
        own, None without a worker; ``waited``: the build's wait for its free-space tallies).

        The build's "label" is reading and labelling: the reads go to "read". With a worker,
        the free-space wait was the worker still labelling ("label wait"), and the worker's
        own label, free-space and picture stages replace the build's pulling past it."""
        self["label"] = self.get("label", 0.0) - self.get("read", 0.0)
        if seconds is None:
            return
        if "free space" in self:
            self["free space"] -= waited
            self["label wait"] = self.get("label wait", 0.0) + waited
        self.spans.pop("label", None)
        for stage in ("label", "free space, labeler process", "picture, labeler process"):
            if stage in seconds:
                self[stage], self.cpu[stage] = seconds[stage], seconds[f"{stage} cpu"]
                name = stage if stage.endswith("labeler process") else f"{stage}, labeler process"
                self.span(name, *seconds[f"{stage} span"])


def _pause_if_asked(stage: str) -> None:
    _crash_if_asked(stage)
    asked, _, marker = os.environ.get(PAUSE_ENV, "").partition(":")
    if asked == stage:
        logger.warning("pausing at stage %r ($%s)", stage, PAUSE_ENV)
        Path(marker).touch()
        time.sleep(120)


def _crash_if_asked(stage: str) -> None:
    asked, _, marker = os.environ.get(CRASH_ENV, "").partition(":")
    if asked != stage or not marker:
        return
    try:  # O_EXCL: of builds running at once, exactly one dies
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return
    logger.warning("dying at stage %r ($%s)", stage, CRASH_ENV)
    os._exit(70)
